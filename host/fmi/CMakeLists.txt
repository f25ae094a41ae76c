# host/fmi: the controller HDL and the plant as FMI 2.0 co-simulation units (docs/fmi.md).
#   build/fmu/amb_controller.fmu   the Verilated controller through the bench's HdlLoop (amb_bench)
#   build/fmu/amb_plant.fmu        the bench's plant (amb_plant)
# Each FMU is a zip of modelDescription.xml (written by fmu_describe_<unit> from the unit's own
# variable table), binaries/linux64/<id>.so (fmi2.cpp + the unit, the project's static libraries
# linked in, only the fmi2* functions exported) and resources/model (the model files the unit
# reads at fmi2Instantiate). Target `fmu`, part of the default build.
#
# The FMI 2.0 headers are the standard's, as the pinned FMPy wheel ships them (requirements.txt),
# not a copy in this repository.
execute_process(
  COMMAND ${AMB_PYTHON} -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))"
  OUTPUT_VARIABLE AMB_FMI_HEADERS OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE amb_fmi_rc ERROR_QUIET)
if(NOT amb_fmi_rc EQUAL 0 OR NOT EXISTS "${AMB_FMI_HEADERS}/fmi2Functions.h")
  message(FATAL_ERROR "no FMI 2.0 headers (fmpy/c-code/fmi2Functions.h) in ${AMB_PYTHON}'s FMPy: "
                      "run scripts/setup.sh (requirements.txt pins fmpy)")
endif()

add_library(amb_fmi_core STATIC unit.cpp)
target_include_directories(amb_fmi_core PUBLIC "${CMAKE_SOURCE_DIR}/host")
target_compile_options(amb_fmi_core PRIVATE -Wall -Wextra)
set_target_properties(amb_fmi_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

set(AMB_FMU_DIR "${CMAKE_BINARY_DIR}/fmu")
# The model files each FMU reads (host/model's ModelBundle): the plant's, the controller
# designs (controller.json, the speed schedule's designs), the program images and the
# interpolator tables. Plots and the generator's reports stay out.
set(amb_fmu_model_files plant.json plant_full.json force_field.json bench_plant.json actuator.json controller.json)
set(amb_fmu_model_dirs_controller controller controller_schedule interp)
set(amb_fmu_model_dirs_plant "")
# Every library linked into an FMU is position-independent: the Verilated controller, amb_golden,
# amb_model and amb_plant (host/plant) are, and the controller unit compiles the bench's
# host/bench/hdl_loop.cpp itself (the one file of amb_bench it needs: amb_bench stays as it is).
set(amb_fmu_links_controller amb_v_amb_controller Eigen3::Eigen)
set(amb_fmu_links_plant amb_plant amb_model)
set(amb_fmu_sources_controller "${CMAKE_SOURCE_DIR}/host/bench/hdl_loop.cpp")
set(amb_fmu_sources_plant "")

set(amb_fmus "")
foreach(unit controller plant)
  set(id amb_${unit})
  set(stage "${AMB_FMU_DIR}/${id}")
  add_library(amb_fmi_${unit}_unit STATIC ${unit}_unit.cpp ${amb_fmu_sources_${unit}})
  target_link_libraries(amb_fmi_${unit}_unit PUBLIC amb_fmi_core ${amb_fmu_links_${unit}})
  target_compile_options(amb_fmi_${unit}_unit PRIVATE -Wall -Wextra)
  set_target_properties(amb_fmi_${unit}_unit PROPERTIES POSITION_INDEPENDENT_CODE ON)

  add_library(${id}_binary SHARED fmi2.cpp)
  target_include_directories(${id}_binary PRIVATE "${AMB_FMI_HEADERS}")
  target_link_libraries(${id}_binary PRIVATE amb_fmi_${unit}_unit
                        "-Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/fmi2.map" -Wl,--no-undefined)
  target_compile_options(${id}_binary PRIVATE -Wall -Wextra)
  set_target_properties(${id}_binary PROPERTIES OUTPUT_NAME ${id} PREFIX ""
                        LIBRARY_OUTPUT_DIRECTORY "${stage}/binaries/linux64"
                        LINK_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fmi2.map")

  add_executable(fmu_describe_${unit} describe.cpp)
  target_link_libraries(fmu_describe_${unit} PRIVATE amb_fmi_${unit}_unit)
  target_compile_options(fmu_describe_${unit} PRIVATE -Wall -Wextra)

  set(copy "")
  foreach(f IN LISTS amb_fmu_model_files)
    list(APPEND copy COMMAND ${CMAKE_COMMAND} -E copy "${AMB_MODEL_DIR}/${f}" "${stage}/resources/model/${f}")
  endforeach()
  foreach(d IN LISTS amb_fmu_model_dirs_${unit})
    list(APPEND copy COMMAND ${CMAKE_COMMAND} -E copy_directory "${AMB_MODEL_DIR}/${d}" "${stage}/resources/model/${d}")
  endforeach()
  add_custom_command(
    OUTPUT "${AMB_FMU_DIR}/${id}.fmu"
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${stage}/resources" "${stage}/modelDescription.xml" "${AMB_FMU_DIR}/${id}.fmu"
    ${copy}
    COMMAND fmu_describe_${unit} "${stage}/resources" "${stage}/modelDescription.xml"
    COMMAND ${CMAKE_COMMAND} -E chdir "${stage}"
            ${CMAKE_COMMAND} -E tar cf "${AMB_FMU_DIR}/${id}.fmu" --format=zip
            modelDescription.xml binaries resources
    DEPENDS ${id}_binary fmu_describe_${unit} "${AMB_MODEL_DIR}/manifest.json"
    COMMENT "Packing build/fmu/${id}.fmu"
    VERBATIM)
  list(APPEND amb_fmus "${AMB_FMU_DIR}/${id}.fmu")
endforeach()
add_custom_target(fmu ALL DEPENDS ${amb_fmus})
add_dependencies(fmu model)
