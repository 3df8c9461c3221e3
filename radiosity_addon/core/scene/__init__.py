"""The scene the core bakes: validated arrays (Scene), polygon geometry, connected regions, contacts."""
