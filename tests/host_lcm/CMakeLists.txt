# tests/host_lcm: the LCM publisher (host/lcm), label unit.
#   host_lcm.publisher  GoogleTest: memq:// round trip, decimation, file:// log, bad URLs and rates
#   host_lcm.log        pytest: the demo's file:// log decoded with the lcm-gen Python types and
#                       checked field by field (CSV mirror and the demo's formulas); udpm:// only
#                       inside a private network namespace, skipped when unshare is not allowed
add_executable(host_lcm_tests test_publisher.cpp)
target_link_libraries(host_lcm_tests PRIVATE amb_lcm amb_types lcm-static GTest::gtest GTest::gtest_main)
target_compile_options(host_lcm_tests PRIVATE -Wall -Wextra)
add_test(NAME host_lcm.publisher COMMAND host_lcm_tests)
set_tests_properties(host_lcm.publisher PROPERTIES LABELS unit TIMEOUT 60)

amb_add_pytest(NAME host_lcm.log FILE tests/host_lcm/test_lcm_log.py MARK unit LABELS unit)
set_property(TEST host_lcm.log APPEND PROPERTY ENVIRONMENT
  "AMB_LCM_DEMO=$<TARGET_FILE:lcm_publish_demo>"
  "AMB_LCM_PYTHON_DIR=${CMAKE_BINARY_DIR}/lcm/python"
  "AMB_LCM_TYPES_JAR=${CMAKE_BINARY_DIR}/lcm/amb_types.jar")
set_tests_properties(host_lcm.log PROPERTIES TIMEOUT 60)
