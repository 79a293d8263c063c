"""The grid searches of supplement B.1, a package so that Hydra finds them as pkg://rmsprl.sweeps."""
