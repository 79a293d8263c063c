"""rmsprl's Hydra plugin that puts the grid searches (``rmsprl/sweeps/``) on the app's config
search path, so that ``rmsprl -m -cn two_door_rm_sprl`` finds them wherever rmsprl is installed."""
