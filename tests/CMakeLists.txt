include(GoogleTest)
set(POM_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real TUM RGB-D fixtures (tests skip when absent)")
set(POM_BIN_DIR ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})

# tests/support: what the tests share (a temporary folder, a child process that is always
# stopped, scene fixtures rendered by a small box ray caster) and two fixture executables.
add_library(pom_test_support STATIC support/box_scene.cpp support/demo_scene.cpp)
target_include_directories(pom_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(pom_test_support PUBLIC pom_memory PRIVATE pom_warnings)
target_compile_definitions(pom_test_support PUBLIC
  POM_SHARED_DATA_DIR="${POM_SHARED_DATA_DIR}" POM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  POM_BIN_DIR="${POM_BIN_DIR}")

# A headless chromium driven through chromedriver (the browser view's test and benchmark).
add_library(pom_webdriver STATIC support/webdriver.cpp)
target_include_directories(pom_webdriver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(pom_webdriver PUBLIC pom_test_support nlohmann_json::nlohmann_json
                      ${OpenCV_LIBS} PRIVATE PkgConfig::HTTPLIB pom_warnings)

# pom_demo_scene --out DIR: the two-table demo scene as a dataset folder.
add_executable(pom_demo_scene support/demo_scene_main.cpp)
target_link_libraries(pom_demo_scene PRIVATE pom_test_support pom_io pom_options pom_warnings)
# A publisher of known samples for the recording round-trip test.
add_executable(pom_test_publisher support/test_publisher.cpp)
target_link_libraries(pom_test_publisher PRIVATE pom_recording pom_warnings)
# A lifting node written only against the IDL (swap_lifting_node_test).
add_executable(alt_lifting integration/alt_lifting.cpp)
target_link_libraries(alt_lifting PRIVATE pom_idl pom_warnings)

# pom_add_test(NAME SOURCE LIBS...): one gtest executable per test file.
function(pom_add_test name src)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${ARGN} pom_test_support pom_warnings
                        GTest::gtest GTest::gtest_main)
  # Test programs stay in build/tests; build/bin holds what a user runs (and the fixtures).
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

# Engine unit tests: the engine and the test support only.
foreach(name camera_test config_test dynamic_split_test image_encoder_test lifting_test
             matching_test memory_test memory_updater_test merge_test object_store_test
             relations_test spatial_test state_rules_test tracks_test history_test drift_test
             surface_tracker_test
             action_buffer_test store_lock_test store_validation_test)
  pom_add_test(${name} unit/${name}.cpp pom_memory)
endforeach()
target_link_libraries(object_store_test PRIVATE SQLite::SQLite3)
target_link_libraries(store_validation_test PRIVATE SQLite::SQLite3)
target_link_libraries(config_test PRIVATE yaml-cpp)
target_link_libraries(action_buffer_test PRIVATE SQLite::SQLite3)
# pom::actions: Appendix D's LLM / VLM steps against a scripted chat backend.
pom_add_test(action_decider_test unit/action_decider_test.cpp pom_actions)
# CLIP's tokenizer and text tower; text_encoder_test runs tools/models/prepare_clip_text.py
# with /usr/bin/python3 and python3-onnx (launch_scripts/setup.sh installs them);
# onnx_detector_test builds its tiny models with tests/support/make_tiny_detectors.py.
foreach(name clip_tokenizer_test text_encoder_test onnx_detector_test)
  pom_add_test(${name} unit/${name}.cpp pom_memory)
endforeach()
pom_add_test(option_set_test unit/option_set_test.cpp pom_options)
pom_add_test(toolbox_test unit/toolbox_test.cpp pom_tools SQLite::SQLite3)
pom_add_test(action_tools_test unit/action_tools_test.cpp pom_tools)
# Needs the real TUM fixtures (read with pom::io).
pom_add_test(box_segmentation_test unit/box_segmentation_test.cpp pom_memory pom_io)
# pom::io, pom::eval, pom::sim.
pom_add_test(dataset_test unit/dataset_test.cpp pom_io ZLIB::ZLIB)
pom_add_test(image_header_test unit/image_header_test.cpp pom_io)
# The node graph's IDL conversions (in process: no DDS domain is joined).
pom_add_test(convert_test unit/convert_test.cpp pom_node_common)
pom_add_test(dataset_roundtrip_test unit/dataset_roundtrip_test.cpp pom_io)
pom_add_test(ground_truth_test unit/ground_truth_test.cpp pom_evaluation)
pom_add_test(evaluation_test unit/evaluation_test.cpp pom_evaluation pom_io)
foreach(name sim_output_test sim_renderer_test sim_scenario_test geometry_detector_test)
  pom_add_test(${name} unit/${name}.cpp pom_simulator pom_evaluation)
endforeach()
pom_add_test(launch_file_test unit/launch_file_test.cpp pom_launch_file)
# pom::node: claims of a domain and the DDS config choice (plain logic, no participant);
# the recording format's checksums.
foreach(name claim_test dds_config_test)
  pom_add_test(${name} unit/${name}.cpp pom_node_common)
endforeach()
pom_add_test(recording_test unit/recording_test.cpp pom_recording)
# pom::llm: the chat client against a local fake endpoint, the ReAct parsers and loop.
pom_add_test(chat_client_test unit/chat_client_test.cpp pom_llm PkgConfig::HTTPLIB)
pom_add_test(react_test unit/react_test.cpp pom_llm)
# The recording reader on malformed files (cases the fuzzer found).
pom_add_test(recording_reader_test unit/recording_reader_test.cpp pom_recording)

# Integration tests run the real executables.
set(POM_EXECUTABLES pom_offline pom_demo_scene pom_eval pom_memory_owner pom_detector
    pom_lifting pom_reid pom_relations pom_replay alt_lifting pom_record pom_test_publisher
    pom_launch pom_vlm_state pom_sim pom_tool_server pom_agent pom_monitor)
foreach(name cabinet_test corrupt_recording_is_refused_test eval_cli_test
             hostile_dataset_frames_are_refused_test hostile_input_is_rejected_test
             imported_recording_replay_equals_offline_test
             narrated_actions_are_recorded_test node_options_are_checked_test
             launcher_restarts_killed_reid_test lossless_replay_equals_offline_test
             offline_cli_test offline_out_never_destroys_a_memory_test
             one_owner_per_database_test corrupt_store_is_refused_test
             owner_restart_loses_nothing_test
             recording_round_trip_is_byte_exact_test swap_lifting_node_test
             tool_server_answers_over_http_and_dds_test second_owner_is_refused_test
             rejected_frame_is_reported_not_resent_test replaying_again_changes_nothing_test
             flipped_bytes_are_caught_test dds_config_flag_wins_test
             unauthorised_writers_change_nothing_test
             unlabelled_stream_through_the_graph_test
             realtime_nodes_take_the_newest_frame_test)
  pom_add_test(${name} integration/${name}.cpp pom_node_common pom_io pom_evaluation
               nlohmann_json::nlohmann_json SQLite::SQLite3)
  add_dependencies(${name} ${POM_EXECUTABLES})
endforeach()

# The browser view: its model in process; the node in a real headless browser.
pom_add_test(view_model_test unit/view_model_test.cpp pom_view_core)
pom_add_test(view_shows_the_memory_in_a_browser_test
             integration/view_shows_the_memory_in_a_browser_test.cpp pom_webdriver pom_node_common
             pom_io)
add_dependencies(view_shows_the_memory_in_a_browser_test pom_demo_scene pom_offline
                 pom_memory_owner pom_detector pom_lifting pom_reid pom_relations pom_replay
                 pom_view)

# pom_agent against a fake LLM endpoint and a fake tool server in the test process.
pom_add_test(agent_cli_test integration/agent_cli_test.cpp pom_llm PkgConfig::HTTPLIB)
add_dependencies(agent_cli_test pom_agent)

target_link_libraries(tool_server_answers_over_http_and_dds_test PRIVATE PkgConfig::HTTPLIB)
# They rewrite recordings in the test (a frame renumbered, a checksum made to match).
target_link_libraries(rejected_frame_is_reported_not_resent_test PRIVATE pom_recording)
target_link_libraries(corrupt_recording_is_refused_test PRIVATE pom_recording)
target_link_libraries(launcher_restarts_killed_reid_test PRIVATE PkgConfig::HTTPLIB)
# The tools on a simulated scenario (pom_sim + pom_offline, then the toolbox in process).
pom_add_test(tools_answer_on_a_simulated_apartment_test
             integration/tools_answer_on_a_simulated_apartment_test.cpp pom_tools pom_simulator
             pom_evaluation)
add_dependencies(tools_answer_on_a_simulated_apartment_test pom_sim pom_offline)

# The soak, two minutes of it: a recording looped through the realtime graph; fails on RSS
# growth over 5 % after the first 30 s or on latency drift (tests/bench/soak.sh).
add_test(NAME soak_two_minutes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench/soak.sh 2
                                       ${CMAKE_BINARY_DIR})
set_tests_properties(soak_two_minutes PROPERTIES ENVIRONMENT
                     "POM_SOAK_DOMAIN=121;POM_SOAK_WARMUP_S=30;POM_SOAK_DRIFT_FACTOR=4;POM_SOAK_DRIFT_MS=100"
                     TIMEOUT 240)

if(POM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(POM_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# The build installs as a package that an outside project can use.
add_test(NAME package_consumer_test
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/consumer_test.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(package_consumer_test PROPERTIES TIMEOUT 600)
