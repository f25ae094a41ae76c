# Controller HDL: amb_controller against its golden model (unit), the sample
# budget and latency (latency), against the float reference (accuracy), lint, and the gate part
# controller_gates.d/hdl.json.
add_library(amb_controller_bench STATIC controller_bench.cpp)
target_include_directories(amb_controller_bench PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(amb_controller_bench PUBLIC amb_v_amb_controller amb_controller_ref amb_golden
                      Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(amb_controller_bench PUBLIC AMB_MODEL_DIR="${AMB_MODEL_DIR}")

add_executable(hdl_controller_tests test_controller_bitexact.cpp)
target_link_libraries(hdl_controller_tests PRIVATE amb_controller_bench GTest::gtest_main)

# A suite chosen by --gtest_filter passes with no test when the names drift: each entry fails
# (FAIL_REGULAR_EXPRESSION, checked besides the exit code) unless at least MIN tests ran and none
# was skipped (the per-variant suites: 4 variants, config/controller.toml). The command stays the
# test executable (scripts/sanitize.sh runs it too).
function(amb_controller_gtest_at_least test min)
  math(EXPR below "${min} - 1")
  set_property(TEST ${test} APPEND PROPERTY FAIL_REGULAR_EXPRESSION
               "\\[==========\\] [0-${below}] tests? from" "\\[  SKIPPED \\]")
endfunction()
add_test(NAME hdl.controller.bitexact COMMAND hdl_controller_tests
         --gtest_filter=*ControllerBitExact*)
set_tests_properties(hdl.controller.bitexact PROPERTIES LABELS unit)

# the double-buffered program banks: bit-exact with shadow traffic, and the glitch test
add_executable(hdl_controller_banks test_controller_banks.cpp)
target_link_libraries(hdl_controller_banks PRIVATE amb_controller_bench GTest::gtest_main)
add_test(NAME hdl.controller.banks COMMAND hdl_controller_banks)
set_tests_properties(hdl.controller.banks PROPERTIES LABELS unit)

add_executable(hdl_controller_accuracy test_controller_accuracy.cpp)
target_link_libraries(hdl_controller_accuracy PRIVATE amb_controller_bench GTest::gtest_main)
add_test(NAME hdl.controller.accuracy COMMAND hdl_controller_accuracy)
set_tests_properties(hdl.controller.accuracy PROPERTIES LABELS accuracy)

add_executable(hdl_controller_timing test_controller_timing.cpp)
target_link_libraries(hdl_controller_timing PRIVATE amb_controller_bench GTest::gtest_main)
add_test(NAME hdl.controller.budget COMMAND hdl_controller_timing
         --gtest_filter=Variants/ControllerBudget*)
set_tests_properties(hdl.controller.budget PROPERTIES LABELS latency)
add_test(NAME hdl.controller.sequencing COMMAND hdl_controller_timing
         --gtest_filter=-Variants/ControllerBudget*)
set_tests_properties(hdl.controller.sequencing PROPERTIES LABELS unit)
amb_controller_gtest_at_least(hdl.controller.bitexact 6)
amb_controller_gtest_at_least(hdl.controller.budget 4)
amb_controller_gtest_at_least(hdl.controller.sequencing 7)

# ---- lint and Icarus ------------------------------------------------------------------------
add_test(NAME hdl.lint.controller
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_controller_hdl.py" --tool verilator
                 --hdl "${CMAKE_SOURCE_DIR}/hdl")
add_test(NAME hdl.iverilog.controller
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_controller_hdl.py" --tool iverilog
                 --hdl "${CMAKE_SOURCE_DIR}/hdl")
set_tests_properties(hdl.lint.controller hdl.iverilog.controller PROPERTIES LABELS unit)

# ---- controller_gates.json: this part's figures (hdl/controller.cmake runs the tool) ----------
add_executable(controller_gates_measure controller_gates_main.cpp)
target_link_libraries(controller_gates_measure PRIVATE amb_controller_bench nlohmann_json::nlohmann_json)

if(NOT TEST controller.gates.build)
  add_test(NAME controller.gates.build
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target controller_gates)
  set_tests_properties(controller.gates.build PROPERTIES FIXTURES_SETUP controller_gates
                       LABELS "unit;latency;accuracy" RESOURCE_LOCK build_tree COST 1000)
endif()
amb_add_pytest(NAME hdl.controller.gates.latency FILE tests/hdl_controller/test_controller_gates.py
               MARK latency LABELS latency DEPENDS_FIXTURES controller_gates)
amb_add_pytest(NAME hdl.controller.gates.accuracy FILE tests/hdl_controller/test_controller_gates.py
               MARK accuracy LABELS accuracy DEPENDS_FIXTURES controller_gates)

# ---- gen/controller_programs.py: images, budget refusals, one-line errors ----------------------
amb_add_pytest(NAME hdl.controller.programs FILE tests/hdl_controller/test_controller_programs.py
               MARK unit LABELS unit)

# ---- a second simulator: Icarus runs amb_controller against the golden controller --------------
include("${CMAKE_CURRENT_SOURCE_DIR}/iverilog_sim.cmake")
