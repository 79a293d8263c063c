"""The learners besides SB3's SAC: sbx-rl's SAC on JAX (``sbx_sac``), the seed-batched SAC of a
seed group (``batched_sac``), and where they compute (``devices``, ``xla``)."""
