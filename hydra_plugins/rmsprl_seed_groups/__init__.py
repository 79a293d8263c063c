"""rmsprl's Hydra plugin, the ``seed_groups`` launcher (Hydra finds plugins in hydra_plugins)."""
