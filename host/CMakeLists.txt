# host/: C++17. golden/ = bit-exact fixed-point models of the HDL blocks (library amb_golden);
# later: plant/, bench/, lcm/.
file(GLOB AMB_HOST_DIRS LIST_DIRECTORIES true CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*")
foreach(dir IN LISTS AMB_HOST_DIRS)
  if(IS_DIRECTORY "${dir}" AND EXISTS "${dir}/CMakeLists.txt")
    add_subdirectory("${dir}")
  endif()
endforeach()
