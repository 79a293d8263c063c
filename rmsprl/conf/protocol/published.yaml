# The protocol of the published code, which made the paper's figures (the default). It is
# cevahir-koprulu/rm-guided-sprl at "UAI final version" (66bb40e); its envs, experiment files
# and teachers are the same at its head (4752f5b). Each value is read by the option that names
# it (teacher.*); what depends on the case is in conf/protocol_case/published_<case>.yaml. The
# protocol table of docs/protocols.md gives every item with the file it comes from. A protocol changes the
# task and the schedules, never the estimator a teacher uses (rm_sprl keeps its gradient).
name: published
self_paced:
  alpha_performance:
    # teachers/spl/self_paced_teacher.py: alpha_function(…, np.abs(mean(values)), …)
    episode: abs  # SPDL, Intermediate SPRL
    # teachers/spl/rm_guided_self_paced_teacher.py: alpha_function(…, mean(values), …), and
    # alpha_functions.py sets a negative value to 0
    rm: clip  # RM-guided SPRL, both estimators
  alpha_discount: false  # the mean discounted return itself, no extra γ
  alpha_max: 1.0e5  # alpha_functions.py: torch.clamp(…, max=1e5)
  alpha_offset: at_k_alpha  # alpha_functions.py: α = 0 while the update count < K_α
  trust_region_kl: old_new  # old_kl_con: KL(ρ_old ‖ ρ_new) <= ε
  # self_paced_wrapper.py: episodes collect in one buffer that the first update, at step
  # K_OFFSET · n_STEP, reads and empties
  warmup_episodes: keep
goal_gan:
  # experiments/*_experiment.py: pretrain_samples = 1000 contexts uniform over the context box
  pretrain_uniform_share: 1.0
