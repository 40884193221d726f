# The learning core: replay, TD3, hierarchy, CHER, dynamic λ, and the acting loops. Links no LCM,
# MuJoCo or SUMO.
cher_add_library(rl
  SOURCES config.cc goals.cc replay.cc schedule_tuner.cc td3.cc learner_core.cc policy.cc chunk_builder.cc
          rollout.cc hiro.cc hac.cc checkpoint_file.cc policy_file.cc
          manager_input.cc params_hash.cc
  PUBLIC_DEPS cher::nn cher::messages cher::envs_core cher::util)
