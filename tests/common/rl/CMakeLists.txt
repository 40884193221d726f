cher_add_test(rl_test
  SOURCES goals_test.cc replay_test.cc rollout_test.cc td3_test.cc schedule_tuner_test.cc cher_gradient_test.cc lambda_test.cc
          checkpoint_test.cc manager_frames_test.cc update_schedule_test.cc test_chunks.cc
  LIBS cher::rl cher::support)
cher_add_test(rl_learning_test SOURCES learning_test.cc learning_bf16_test.cc test_chunks.cc LIBS cher::rl cher::support TIMEOUT 300)
cher_add_test(rl_baselines_test SOURCES hiro_test.cc hac_test.cc LIBS cher::rl cher::support)
cher_add_test(rl_transfer_test SOURCES transfer_test.cc test_chunks.cc LIBS cher::rl cher::support cher::envs)
cher_add_test(rl_baselines_learning_test SOURCES baselines_learning_test.cc test_chunks.cc LIBS cher::rl cher::support
  TIMEOUT 300)
cher_add_test(rl_baselines_config_test SOURCES baselines_config_test.cc LIBS cher::config)
cher_add_test(rl_terminal_test SOURCES terminal_test.cc test_chunks.cc LIBS cher::rl cher::support cher::envs)
# a rollout on Visual Ant Maze draws the images its manager and replay read, and only those
cher_add_test(rl_visual_rollout_test SOURCES visual_rollout_test.cc
  LIBS cher::rl cher::envs_mujoco_render cher::envs_mujoco)
