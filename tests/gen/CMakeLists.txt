# One ctest entry per (test file, marker): every pytest test here is marked `unit` or `accuracy`
# or `portability` (strict markers, see pytest.ini), and the ctest label is the marker.
file(GLOB AMB_GEN_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/test_*.py")
foreach(test_file IN LISTS AMB_GEN_TESTS)
  get_filename_component(stem "${test_file}" NAME_WE)
  string(REGEX REPLACE "^test_" "" stem "${stem}")
  file(READ "${test_file}" body)
  file(RELATIVE_PATH rel "${CMAKE_SOURCE_DIR}" "${test_file}")
  foreach(mark unit accuracy portability)
    if(body MATCHES "pytest\\.mark\\.${mark}")
      amb_add_pytest(NAME gen.${stem}.${mark} FILE ${rel} MARK ${mark} LABELS ${mark})
    endif()
  endforeach()
endforeach()
