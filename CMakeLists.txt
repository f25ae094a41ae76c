cmake_minimum_required(VERSION 3.25)
project(amb_hil LANGUAGES C CXX)

# Release by default: a Verilated model at -O0 runs about 15x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(AMB_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python of the project venv (scripts/setup.sh makes it)")
if(NOT EXISTS "${AMB_PYTHON}")
  message(FATAL_ERROR "AMB_PYTHON=${AMB_PYTHON} does not exist: run scripts/setup.sh first")
endif()

# Where the generator writes the model artefacts, and where reports go.
set(AMB_MODEL_DIR "${CMAKE_BINARY_DIR}/model")
set(AMB_REPORT_DIR "${CMAKE_BINARY_DIR}/reports")
file(MAKE_DIRECTORY "${AMB_MODEL_DIR}" "${AMB_REPORT_DIR}")

include(cmake/Dependencies.cmake)
include(cmake/AmbTesting.cmake)

enable_testing()
add_subdirectory(gen)
add_subdirectory(hdl)
add_subdirectory(verilator)
add_subdirectory(host)
add_subdirectory(tests)
