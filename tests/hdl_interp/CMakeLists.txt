# The force-field interpolators (section VI-A, Table III): bit-exactness of the
# Verilated HDL against the golden models (unit), lint and Icarus (unit), and the Table III gates
# read from build/reports/hdl_gates.json (latency, accuracy; hdl/interp.cmake writes the part).

add_executable(hdl_interp_tests test_interp.cpp)
target_link_libraries(hdl_interp_tests PRIVATE amb_v_interp amb_golden GTest::gtest_main)
target_compile_definitions(hdl_interp_tests PRIVATE AMB_MODEL_DIR="${AMB_MODEL_DIR}")
add_dependencies(hdl_interp_tests model)
add_test(NAME hdl.interp.bitexact COMMAND hdl_interp_tests --gtest_filter=-*LatencyCounter)
add_test(NAME hdl.interp.latency COMMAND hdl_interp_tests --gtest_filter=*LatencyCounter)
set_tests_properties(hdl.interp.bitexact PROPERTIES LABELS unit)
set_tests_properties(hdl.interp.latency PROPERTIES LABELS latency)

# latency and dense-grid runs for the gate report
add_executable(interp_bench interp_bench.cpp)
target_link_libraries(interp_bench PRIVATE amb_v_interp CLI11::CLI11 nlohmann_json::nlohmann_json)

add_test(NAME hdl.lint.interp
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_interp_hdl.py" --tool verilator --hdl "${CMAKE_SOURCE_DIR}/hdl")
add_test(NAME hdl.iverilog.interp
         COMMAND ${AMB_PYTHON} "${CMAKE_CURRENT_SOURCE_DIR}/check_interp_hdl.py" --tool iverilog --hdl "${CMAKE_SOURCE_DIR}/hdl")
set_tests_properties(hdl.lint.interp hdl.iverilog.interp PROPERTIES LABELS unit)

# ---- Table III gates from build/reports/hdl_gates.json -------------------------------------
# The fixture test that builds `hdl_gates` is shared with the MAC engine's part. if(TEST) only sees
# tests of this directory, so a part that defines it elsewhere is found by reading its
# CMakeLists (tests/hdl_mac does); only when none does, this one defines it.
set(_amb_gates_fixture_elsewhere FALSE)
file(GLOB _amb_test_lists "${CMAKE_SOURCE_DIR}/tests/*/CMakeLists.txt")
foreach(_list IN LISTS _amb_test_lists)
  if(NOT _list STREQUAL "${CMAKE_CURRENT_LIST_FILE}")
    file(READ "${_list}" _body)
    if(_body MATCHES "add_test\\(NAME hdl\\.gates\\.build")
      set(_amb_gates_fixture_elsewhere TRUE)
    endif()
  endif()
endforeach()
if(NOT TEST hdl.gates.build AND NOT _amb_gates_fixture_elsewhere)
  add_test(NAME hdl.gates.build COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target hdl_gates)
  set_tests_properties(hdl.gates.build PROPERTIES FIXTURES_SETUP hdl_gates LABELS "unit;latency;accuracy"
                       RESOURCE_LOCK build_tree COST 500)
endif()
amb_add_pytest(NAME hdl.interp.gates.latency FILE tests/hdl_interp/test_interp_gates.py MARK latency
               LABELS latency DEPENDS_FIXTURES hdl_gates)
amb_add_pytest(NAME hdl.interp.gates.accuracy FILE tests/hdl_interp/test_interp_gates.py MARK accuracy
               LABELS accuracy DEPENDS_FIXTURES hdl_gates)

# ---- a second simulator: Icarus runs both interpolators against the golden models ---------------
include("${CMAKE_CURRENT_SOURCE_DIR}/iverilog_sim.cmake")
