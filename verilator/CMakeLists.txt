# Verilated models: each verilator/<top>.cmake calls verilate() for one HDL top and builds its
# thin C++ wrapper (verilator/<top>_model.{h,cpp}) into a library amb_v_<top>.
file(GLOB AMB_VERILATOR_PARTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(part IN LISTS AMB_VERILATOR_PARTS)
  include("${part}")
endforeach()

# Verilator's runtime (verilated.cpp, verilated_threads.cpp, verilated_fst_c.cpp) compiled once:
# verilate() adds its files to every model library it is called for, which compiled them once per
# library (four times in each build tree). They move into one library, amb_verilated_runtime,
# that every model library links. It is compiled with FST tracing on (the union of the models'
# needs; a model built without tracing links it the same: in Verilator 5.006 VM_TRACE only
# defines WAVES in verilated.h, no layout); coverage and SystemC would change the runtime, so a
# model library asking for either stops the configuration (check below).
get_property(amb_model_targets DIRECTORY PROPERTY BUILDSYSTEM_TARGETS)
set(amb_runtime_sources "")
set(amb_runtime_models "")
foreach(target IN LISTS amb_model_targets)
  get_target_property(type ${target} TYPE)
  if(NOT type STREQUAL "STATIC_LIBRARY")
    continue()
  endif()
  get_target_property(sources ${target} SOURCES)
  set(kept "")
  set(found FALSE)
  foreach(source IN LISTS sources)
    if(source MATCHES "^${VERILATOR_ROOT}/include/[^/]+\\.(cpp|c)$")
      list(APPEND amb_runtime_sources "${source}")
      set(found TRUE)
    else()
      list(APPEND kept "${source}")
    endif()
  endforeach()
  if(found)
    get_target_property(coverage ${target} VERILATOR_COVERAGE)
    get_target_property(systemc ${target} VERILATOR_SYSTEMC)
    if(coverage OR systemc)
      message(FATAL_ERROR "${target}: a Verilated model with COVERAGE or SYSTEMC cannot share "
                          "amb_verilated_runtime (built without them): give it its own (verilator/CMakeLists.txt)")
    endif()
    set_property(TARGET ${target} PROPERTY SOURCES "${kept}")
    list(APPEND amb_runtime_models ${target})
  endif()
endforeach()
list(REMOVE_DUPLICATES amb_runtime_sources)
if(NOT amb_runtime_sources)
  message(FATAL_ERROR "verilator/CMakeLists.txt: no Verilator runtime source found in the model libraries")
endif()
add_library(amb_verilated_runtime STATIC ${amb_runtime_sources})
target_include_directories(amb_verilated_runtime PUBLIC "${VERILATOR_ROOT}/include" "${VERILATOR_ROOT}/include/vltstd")
target_compile_definitions(amb_verilated_runtime PRIVATE VM_COVERAGE=0 VM_SC=0 VM_TRACE=1 VM_TRACE_VCD=0 VM_TRACE_FST=1)
list(GET amb_runtime_models 0 amb_first_model)
get_target_property(amb_model_links ${amb_first_model} INTERFACE_LINK_LIBRARIES)
foreach(link IN LISTS amb_model_links)   # what verilate() links: -pthread, -lz, -latomic
  if(NOT TARGET ${link})
    target_link_libraries(amb_verilated_runtime PUBLIC ${link})
  endif()
endforeach()
set_target_properties(amb_verilated_runtime PROPERTIES POSITION_INDEPENDENT_CODE ON)
foreach(target IN LISTS amb_runtime_models)
  target_link_libraries(${target} PUBLIC amb_verilated_runtime)
endforeach()
