"""Light: the light sources (sources), emitting surfaces sampled like lights (emitters), which emitters
count as lights (selection), the estimators of direct light at points (estimators, visibility) and at
patches (direct)."""
