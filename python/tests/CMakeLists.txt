# The Python module vs lwit-run (check_python_agent.py): the same actions, probabilities,
# objects, masks and detections, exactly, at --threads 2.
set(LWIT_PY_AGENT_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
# Bring your own perception: the policy fixtures' episodes through Agent.step_detections.
add_test(NAME test_python_byo COMMAND ${LWIT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_python_agent.py
  byo $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/policy ${LWIT_PY_AGENT_WORK}/byo)
set_tests_properties(test_python_byo PROPERTIES LABELS "python" FIXTURES_REQUIRED policy_ref
  ENVIRONMENT "PYTHONPATH=${LWIT_PYTHON_DIR}")
# Camera frames: the example episodes' first two frames through Agent.step (40 views; the full
# detector costs about a second per view) against lwit-run's outputs on them (the setup test
# lwit_run_frames of tests/agent, which test_pipeline checks against torchvision).
add_test(NAME test_python_frames COMMAND ${LWIT_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_python_agent.py
  frames ${LWIT_RUN_FRAMES} ${LWIT_FIXTURES_DIR}/model/model.lwt --frames 2)
set_tests_properties(test_python_frames PROPERTIES LABELS "python;slow"
  FIXTURES_REQUIRED "model_ref;lwit_run_frames" ENVIRONMENT "PYTHONPATH=${LWIT_PYTHON_DIR}" TIMEOUT 1200)

lwit_test_costs(PLAIN test_python_frames 70 test_python_byo 25)
