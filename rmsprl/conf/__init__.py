"""The app's configs (Hydra's config groups), a package so that Hydra finds them as pkg://rmsprl.conf."""
