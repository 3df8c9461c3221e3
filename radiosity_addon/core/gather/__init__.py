"""The final gather: the irradiance at any surface point from the solution (final), the near elements read
exactly (near_field), with their radiosity read where the rays hit them (near)."""
