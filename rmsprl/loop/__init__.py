"""The curriculum loop of SPEC §2: one iteration (``curriculum``), evaluation on the target's
contexts (``evaluation``), and its two drivers — one run inside SB3's ``learn`` (``runner`` with
``callbacks``) and the seeds of a setting in lockstep (``seed_group``, its envs stepped together
by ``lockstep``)."""
