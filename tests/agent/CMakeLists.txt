# lwit_io (the file I/O of examples/), the agent and lwit-run.
lwit_add_doctest(test_lwit_io_npy SOURCES test_npy.cpp LIBS lwit_io LABELS io)
lwit_add_doctest(test_lwit_io_json SOURCES test_json.cpp LIBS lwit_io LABELS io)
lwit_add_doctest(test_lwit_io_episode SOURCES test_episode.cpp LIBS lwit_io LABELS io)

# The agent on the policy fixtures' BYO episodes (fixture policy_ref: tests/policy).
lwit_add_doctest(test_agent_byo SOURCES test_agent_byo.cpp LIBS lwit_io lwit_threads
  LABELS agent FIXTURES policy_ref)

# The agent on frames with the full converted model (fixture model_ref: tests/converter).
lwit_add_doctest(test_agent_frames SOURCES test_agent_frames.cpp LIBS lwit_io lwit_threads
  LABELS "agent;slow" FIXTURES "model_ref;model_int8_ref")

if(TARGET lwit-run)
  set(LWIT_AGENT_WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
  # lwit-run vs the reference policy on BYO episodes (1e-4), masks, 1 vs 2 threads.
  lwit_add_pytest(test_lwit_run_byo ${CMAKE_CURRENT_SOURCE_DIR}/check_lwit_run_byo.py
    $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/policy ${LWIT_AGENT_WORK}/byo)
  set_tests_properties(test_lwit_run_byo PROPERTIES FIXTURES_REQUIRED policy_ref)
  # lwit-run's exit codes and one-line messages on bad input.
  lwit_add_pytest(test_lwit_run_errors ${CMAKE_CURRENT_SOURCE_DIR}/check_lwit_run_errors.py
    $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/policy/policy.lwt
    ${LWIT_FIXTURES_DIR}/policy/episodes/mixed ${LWIT_AGENT_WORK}/errors)
  set_tests_properties(test_lwit_run_errors PROPERTIES FIXTURES_REQUIRED policy_ref)
  # lwit-run on hostile input and faults (issue 11): special files, huge inputs, image bombs,
  # bad texts and numbers, paths out of the episode, output symlinks, failed writes, SIGINT.
  set(LWIT_HOSTILE_ARGS)
  if(LWIT_SANITIZE)
    set(LWIT_HOSTILE_ARGS --sanitized)
  endif()
  lwit_add_pytest(test_lwit_run_hostile ${CMAKE_CURRENT_SOURCE_DIR}/check_lwit_run_hostile.py
    $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/policy/policy.lwt
    ${LWIT_FIXTURES_DIR}/policy/episodes/mixed ${LWIT_AGENT_WORK}/hostile ${LWIT_HOSTILE_ARGS})
  set_tests_properties(test_lwit_run_hostile PROPERTIES FIXTURES_REQUIRED policy_ref TIMEOUT 900)
  # lwit-run names the precision (read from the file) and kernel body it runs, once on stderr.
  lwit_add_pytest(test_lwit_run_precision ${CMAKE_CURRENT_SOURCE_DIR}/check_lwit_run_precision.py
    $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/model_int8/model.lwt ${LWIT_FIXTURES_DIR}/model/model.lwt
    ${PROJECT_SOURCE_DIR}/examples/episodes/heat_potato ${LWIT_AGENT_WORK}/precision)
  set_tests_properties(test_lwit_run_precision PROPERTIES FIXTURES_REQUIRED "model_ref;model_int8_ref"
    LABELS "python;agent;int8" TIMEOUT 900)
  # lwit-run (--threads 2) on the example episodes' first two frames, once, for the two checks
  # of its outputs (fixture lwit_run_frames): test_pipeline here and test_python_frames
  # (python/tests/).
  set(LWIT_RUN_FRAMES ${LWIT_AGENT_WORK}/lwit_run_frames CACHE INTERNAL "lwit_run_episodes.py's output")
  lwit_add_pytest(lwit_run_frames ${CMAKE_CURRENT_SOURCE_DIR}/lwit_run_episodes.py
    $<TARGET_FILE:lwit-run> ${LWIT_FIXTURES_DIR}/model/model.lwt ${LWIT_RUN_FRAMES} --frames 2 --threads 2)
  set_tests_properties(lwit_run_frames PROPERTIES FIXTURES_SETUP lwit_run_frames FIXTURES_REQUIRED model_ref
    LABELS "python;agent" TIMEOUT 900)
  # The whole pipeline: lwit-run on example episodes vs torchvision + the reference policy
  # (the first two frames of two episodes: 20 views; torchvision costs a second or more per view).
  lwit_add_pytest(test_pipeline ${CMAKE_CURRENT_SOURCE_DIR}/check_pipeline.py
    ${LWIT_RUN_FRAMES} ${LWIT_FIXTURES_DIR}/model
    --episodes heat_potato,look_at_book_in_light --frames 2 --threads 2)
  set_tests_properties(test_pipeline PROPERTIES FIXTURES_REQUIRED "model_ref;lwit_run_frames"
    LABELS "python;parity;slow" TIMEOUT 1200)
endif()

# Fault injection (policy_ref): workspace sizes and alignments, thread pools that get fewer
# threads than asked, two agents in two threads on one mapped model.
lwit_add_doctest(test_agent_faults SOURCES test_agent_faults.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/thread_start_faults.cpp
  LIBS lwit_io lwit_threads ${CMAKE_DL_LIBS} LABELS agent FIXTURES policy_ref)
# The same with frames (model_ref): misaligned workspaces, pools short of threads, two agents.
lwit_add_doctest(test_agent_frames_faults SOURCES test_agent_frames_faults.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/thread_start_faults.cpp
  LIBS lwit_io lwit_threads ${CMAKE_DL_LIBS} LABELS "agent;slow" FIXTURES model_ref)
# (Left out, like the other lwit_io tests, in a build without lwit_io.)
if(TEST test_agent_faults)
  set_tests_properties(test_agent_faults PROPERTIES TIMEOUT 900)
  # Under the sanitizers the two workspace sweeps (a policy step per size or alignment:
  # over 10 minutes under ASan) are left to the plain build's run; the other cases run.
  if(LWIT_SANITIZE)
    set_tests_properties(test_agent_faults PROPERTIES LABELS "agent;slow")
    add_test(NAME test_agent_faults_sanitized COMMAND test_agent_faults
      "--test-case-exclude=Agent: the minimum workspace*,Policy: a workspace of any size*")
    # One round of the runs repeated only to run the same code again (test_harness.h's
    # test_rounds), here and in test_agent_byo: the plain build's run repeats them.
    set_tests_properties(test_agent_faults_sanitized PROPERTIES LABELS agent FIXTURES_REQUIRED policy_ref
      TIMEOUT 900 ENVIRONMENT LWIT_TEST_ROUNDS=1)
  endif()
endif()
if(LWIT_SANITIZE AND TEST test_agent_byo)
  set_tests_properties(test_agent_byo PROPERTIES ENVIRONMENT LWIT_TEST_ROUNDS=1)
endif()
if(TEST test_agent_frames_faults)
  set_tests_properties(test_agent_frames_faults PROPERTIES TIMEOUT 1800)
endif()

lwit_test_costs(PLAIN test_agent_frames_faults 145 test_pipeline 100 test_agent_frames 80 lwit_run_frames 30
  test_agent_faults 45
  SANITIZED test_agent_faults_sanitized 210 test_agent_byo 175 test_lwit_run_hostile 105
  test_lwit_run_errors 55 test_lwit_run_byo 55)
