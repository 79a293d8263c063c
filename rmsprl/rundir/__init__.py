"""The run directory: its files and where they are (``layout``), how each is written
(``atomic``, ``signals``), checkpoints, what a start finds there (``planning``), Hydra's metadata
(``hydra_run``), the commit that made it (``provenance``) and keeping runs in the repository
(``keep``)."""
