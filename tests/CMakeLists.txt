# Every folder under tests/ with a CMakeLists.txt adds its own tests
# (tests/gen: pytest of the generator; tests/hdl_*: GoogleTest against Verilated models; ...).
file(GLOB AMB_TEST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
foreach(dir IN LISTS AMB_TEST_DIRS)
  if(IS_DIRECTORY "${dir}" AND EXISTS "${dir}/CMakeLists.txt")
    add_subdirectory("${dir}")
  endif()
endforeach()
