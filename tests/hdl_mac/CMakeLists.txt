# MAC engine, dual-port BRAM and plant emulator (Table IV): bit-exactness (unit), plant
# update latency (latency), closed-loop accuracy and Table IV resources (accuracy), lint.

# ---- shared vectors: gen/emit.py's programs and integer-model results ----------------------
set(AMB_MAC_VECTORS "${CMAKE_CURRENT_BINARY_DIR}/mac_vectors.json")
add_custom_command(
  OUTPUT "${AMB_MAC_VECTORS}"
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1
          ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/make_vectors.py" --out "${AMB_MAC_VECTORS}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/make_vectors.py" "${CMAKE_SOURCE_DIR}/gen/emit.py"
          "${CMAKE_SOURCE_DIR}/gen/fixedpoint.py" "${CMAKE_SOURCE_DIR}/gen/contract.py"
          "${CMAKE_SOURCE_DIR}/config/hardware.toml"
  COMMENT "hdl_mac: compiling the shared MAC test vectors"
  VERBATIM)
add_custom_target(hdl_mac_vectors ALL DEPENDS "${AMB_MAC_VECTORS}")

# ---- bit-exactness: Verilated mac_engine (1/2/4 lanes) == golden == emit ----------------------
add_executable(hdl_mac_tests test_mac_engine.cpp mac_engine_harness.cpp)
target_include_directories(hdl_mac_tests PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(hdl_mac_tests PRIVATE amb_v_mac_engine amb_golden GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(hdl_mac_tests PRIVATE AMB_MAC_VECTORS="${AMB_MAC_VECTORS}")
add_dependencies(hdl_mac_tests hdl_mac_vectors)
add_test(NAME hdl.mac.bitexact COMMAND hdl_mac_tests)
set_tests_properties(hdl.mac.bitexact PROPERTIES LABELS unit)

# ---- lint and Icarus ------------------------------------------------------------------------
add_test(NAME hdl.lint.mac
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_hdl.py" --tool verilator --hdl "${CMAKE_SOURCE_DIR}/hdl")
add_test(NAME hdl.iverilog.mac
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_hdl.py" --tool iverilog --hdl "${CMAKE_SOURCE_DIR}/hdl")
set_tests_properties(hdl.lint.mac hdl.iverilog.mac PROPERTIES LABELS unit)

# ---- the plant emulator on the real plant (build/model/plant.json, images from gen/emit.py) ----
add_library(amb_mac_plant_reference STATIC plant_reference.cpp)
target_include_directories(amb_mac_plant_reference PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(amb_mac_plant_reference PUBLIC Eigen3::Eigen amb_golden PRIVATE nlohmann_json::nlohmann_json)

add_executable(plant_emulator_tests test_plant_emulator.cpp)
target_link_libraries(plant_emulator_tests PRIVATE amb_v_plant_emulator amb_mac_plant_reference GTest::gtest_main)
target_compile_definitions(plant_emulator_tests PRIVATE AMB_PLANT_JSON="${AMB_MODEL_DIR}/plant.json")
# A suite chosen by --gtest_filter passes with no test when the names drift: each entry fails
# (FAIL_REGULAR_EXPRESSION, checked besides the exit code) unless at least MIN tests ran and none
# was skipped. The command stays the test executable (scripts/sanitize.sh runs it too).
function(amb_gtest_at_least test min)
  math(EXPR below "${min} - 1")
  set_property(TEST ${test} APPEND PROPERTY FAIL_REGULAR_EXPRESSION
               "\\[==========\\] [0-${below}] tests? from" "\\[  SKIPPED \\]")
endfunction()
add_test(NAME hdl.mac.plant.unit COMMAND plant_emulator_tests
         --gtest_filter=PlantEmulatorImages.*:PlantEmulatorBitExact.*:PlantEmulatorTrace.*:PlantEmulatorLockStep.*)
add_test(NAME hdl.mac.plant.latency COMMAND plant_emulator_tests
         --gtest_filter=PlantEmulatorLatency.*)
add_test(NAME hdl.mac.plant.accuracy COMMAND plant_emulator_tests
         --gtest_filter=PlantEmulatorAccuracy.*)
set_tests_properties(hdl.mac.plant.unit PROPERTIES LABELS unit)
set_tests_properties(hdl.mac.plant.latency PROPERTIES LABELS latency)
set_tests_properties(hdl.mac.plant.accuracy PROPERTIES LABELS accuracy)
amb_gtest_at_least(hdl.mac.plant.unit 4)
amb_gtest_at_least(hdl.mac.plant.latency 1)
amb_gtest_at_least(hdl.mac.plant.accuracy 1)

# the latency figure of the gate report (hdl/mac.cmake runs it for hdl_gates_mac)
add_executable(plant_latency plant_latency_main.cpp)
target_link_libraries(plant_latency PRIVATE amb_v_plant_emulator nlohmann_json::nlohmann_json)

# ---- Table IV gates from build/reports/hdl_gates.json -----------------------------------------
if(NOT TEST hdl.gates.build)
  add_test(NAME hdl.gates.build
           COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target hdl_gates)
  set_tests_properties(hdl.gates.build PROPERTIES FIXTURES_SETUP hdl_gates LABELS "unit;latency;accuracy"
                       RESOURCE_LOCK build_tree COST 500)
endif()
amb_add_pytest(NAME hdl.mac.gates.latency FILE tests/hdl_mac/test_mac_gates.py MARK latency
               LABELS latency DEPENDS_FIXTURES hdl_gates)
amb_add_pytest(NAME hdl.mac.gates.resources FILE tests/hdl_mac/test_mac_gates.py MARK accuracy
               LABELS accuracy DEPENDS_FIXTURES hdl_gates)

# ---- a second simulator: Icarus runs compiled programs against gen/emit's integer model ---------
amb_add_pytest(NAME hdl.mac.iverilog_sim FILE tests/hdl_mac/test_iverilog_sim.py MARK unit LABELS unit)

# ---- the nonlinear plant emulator (hdl/plant_emulator_nonlinear.sv) == its golden model ----------
add_executable(plant_emulator_nonlinear_tests test_plant_emulator_nonlinear.cpp)
target_link_libraries(plant_emulator_nonlinear_tests PRIVATE amb_v_plant_emulator_nonlinear amb_golden
                      GTest::gtest_main nlohmann_json::nlohmann_json)
string(REPLACE ";" "\\;" amb_emulator_nl_params_def "${AMB_EMULATOR_NL_PARAMS}")
target_compile_definitions(plant_emulator_nonlinear_tests PRIVATE
  "AMB_EMULATOR_NL_PARAMS=\"${amb_emulator_nl_params_def}\"")
add_test(NAME hdl.emulator.bitexact COMMAND plant_emulator_nonlinear_tests)
set_tests_properties(hdl.emulator.bitexact PROPERTIES LABELS "unit;emulator")
amb_gtest_at_least(hdl.emulator.bitexact 2)
amb_add_pytest(NAME hdl.emulator.iverilog_sim FILE tests/hdl_mac/test_iverilog_emulator.py MARK unit LABELS "unit;emulator")
