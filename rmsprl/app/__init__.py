"""The application around the loop: a job's life (``jobs``, ``seed_group_jobs``), every object
built from the config (``build``), the output directory's check (``hydra_callbacks``),
``--help`` (``cli_help``), tracking, and the other commands (``play``: ``rmsprl-play``;
``check_mapping``)."""
