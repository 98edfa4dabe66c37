# Frame descriptors, convert_frame() (vs torch's antialiased bilinear interpolate) and the
# agent on frames of every format (fixture model_ref: tests/converter).
lwit_add_doctest(test_frames SOURCES test_frames.cpp LABELS frames)

add_executable(frame_convert_cli frame_convert_cli.cpp)
target_link_libraries(frame_convert_cli PRIVATE lwit lwit_warnings)
lwit_add_pytest(test_convert_frame_torch ${CMAKE_CURRENT_SOURCE_DIR}/check_convert_frame.py
  $<TARGET_FILE:frame_convert_cli> ${CMAKE_CURRENT_BINARY_DIR}/work)

lwit_add_doctest(test_agent_frame_formats SOURCES test_agent_frame_formats.cpp LIBS lwit_io lwit_threads
  LABELS "agent;frames;slow" FIXTURES model_ref)

lwit_test_costs(PLAIN test_agent_frame_formats 60)
