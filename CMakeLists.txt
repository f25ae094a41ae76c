cmake_minimum_required(VERSION 3.25)
project(amb_hil LANGUAGES C CXX)

# Release by default: a Verilated model at -O0 runs about 15x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The plant's floating point is the same bits on every x86-64 CPU: no fused multiply-add contraction,
# even when a user adds -march=native (docs/architecture.md, "Across CPUs").
add_compile_options(-ffp-contract=off)

set(AMB_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python of the project venv (scripts/setup.sh makes it)")
if(NOT EXISTS "${AMB_PYTHON}")
  message(FATAL_ERROR "AMB_PYTHON=${AMB_PYTHON} does not exist: run scripts/setup.sh first")
endif()

# The hardware contract (config/hardware.toml, read by gen/contract.py): clock, sample, axes, word
# formats, the MAC engine's depths and pipeline. Written here, at configure time, as the C++ header
# build/contract/amb_contract.h (every target includes it as "amb_contract.h") and the CMake
# variables AMB_CONTRACT_<NAME>; editing the file or gen/contract.py configures again, and a bad
# value stops the configure with the generator's one-line error.
set(AMB_CONTRACT_DIR "${CMAKE_BINARY_DIR}/contract")
execute_process(
  COMMAND ${CMAKE_COMMAND} -E env PYTHONDONTWRITEBYTECODE=1 MPLBACKEND=Agg
          ${AMB_PYTHON} -m gen contract --out "${AMB_CONTRACT_DIR}"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  RESULT_VARIABLE amb_contract_rc
  ERROR_VARIABLE amb_contract_err)
if(NOT amb_contract_rc EQUAL 0)
  message(FATAL_ERROR "the hardware contract (config/hardware.toml): ${amb_contract_err}")
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  "${CMAKE_SOURCE_DIR}/config/hardware.toml" "${CMAKE_SOURCE_DIR}/gen/contract.py"
  "${CMAKE_SOURCE_DIR}/hdl/amb_pkg.sv")
# The HDL's copy of the package (hdl/amb_pkg.sv, so that hdl/ stands alone for any HDL tool) must be
# what the contract gives now.
file(READ "${AMB_CONTRACT_DIR}/amb_pkg.sv" amb_pkg_now)
file(READ "${CMAKE_SOURCE_DIR}/hdl/amb_pkg.sv" amb_pkg_hdl)
if(NOT amb_pkg_now STREQUAL amb_pkg_hdl)
  message(FATAL_ERROR "hdl/amb_pkg.sv is not what config/hardware.toml gives: run "
                      "`.venv/bin/python -m gen contract --hdl hdl` (the file is generated, never edited)")
endif()
include("${AMB_CONTRACT_DIR}/amb_contract.cmake")
include_directories("${AMB_CONTRACT_DIR}")

# Where the generator writes the model artefacts, and where reports go.
set(AMB_MODEL_DIR "${CMAKE_BINARY_DIR}/model")
set(AMB_REPORT_DIR "${CMAKE_BINARY_DIR}/reports")
file(MAKE_DIRECTORY "${AMB_MODEL_DIR}" "${AMB_REPORT_DIR}")

include(cmake/Dependencies.cmake)
include(cmake/HdlSources.cmake)
include(cmake/EmulatorParameters.cmake)
include(cmake/AmbTesting.cmake)
include(cmake/Sanitizers.cmake)

enable_testing()
add_subdirectory(gen)
add_subdirectory(hdl)
add_subdirectory(verilator)
add_subdirectory(host)
add_subdirectory(tests)

# build/reports/hdl_gates.json: every part that measures HDL gate figures adds a custom target
# writing build/reports/hdl_gates.d/<part>.json and registers it with
#   set_property(GLOBAL APPEND PROPERTY AMB_HDL_GATE_PARTS <target>)
# `cmake --build build --target hdl_gates` runs them all and merges the parts.
get_property(AMB_HDL_GATE_PARTS GLOBAL PROPERTY AMB_HDL_GATE_PARTS)
add_custom_target(hdl_gates
  COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/scripts/merge_gates.py"
          --parts "${AMB_REPORT_DIR}/hdl_gates.d" --out "${AMB_REPORT_DIR}/hdl_gates.json"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  COMMENT "Merging HDL gate figures into build/reports/hdl_gates.json")
if(AMB_HDL_GATE_PARTS)
  add_dependencies(hdl_gates ${AMB_HDL_GATE_PARTS})
endif()
# Same for the controller's gate parts: AMB_CONTROLLER_GATE_PARTS -> controller_gates.json.
get_property(AMB_CONTROLLER_GATE_PARTS GLOBAL PROPERTY AMB_CONTROLLER_GATE_PARTS)
add_custom_target(controller_gates
  COMMAND ${AMB_PYTHON} "${CMAKE_SOURCE_DIR}/scripts/merge_gates.py"
          --parts "${AMB_REPORT_DIR}/controller_gates.d" --out "${AMB_REPORT_DIR}/controller_gates.json"
  WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}"
  COMMENT "Merging controller gate figures into build/reports/controller_gates.json")
if(AMB_CONTROLLER_GATE_PARTS)
  add_dependencies(controller_gates ${AMB_CONTROLLER_GATE_PARTS})
endif()
