# Hydra's default job logging without its file handler: the app opens the run's log file
# (rmsprl.log) itself once a start is accepted (rmsprl/rundir/hydra_run.py), so that a refused start
# leaves an existing run directory as it was.
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
root:
  level: INFO
  handlers: [console]
# Libraries' start-up chatter at INFO: PyOpenGL's "No OpenGL_accelerate module loaded" (MuJoCo's
# renderer) and JAX's "Unable to initialize backend 'tpu'" (the JAX learners); their warnings
# still show.
loggers:
  OpenGL:
    level: WARNING
  jax._src.xla_bridge:
    level: WARNING

disable_existing_loggers: false
