# Third-party packages, found once here so later parts only add targets.
find_package(verilator 5 REQUIRED HINTS $ENV{VERILATOR_ROOT} /usr/share/verilator)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(GTest 1.12 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(Threads REQUIRED)

# LCM from the PyPI wheel (lcm==1.5.3): its config names a GLib2::glib target it never defines.
find_library(AMB_GLIB2_LIBRARY NAMES glib-2.0 libglib-2.0.so.0 REQUIRED)
find_path(AMB_GLIB2_INCLUDE glib.h PATH_SUFFIXES glib-2.0)
if(NOT TARGET GLib2::glib)
  add_library(GLib2::glib UNKNOWN IMPORTED)
  set_target_properties(GLib2::glib PROPERTIES IMPORTED_LOCATION "${AMB_GLIB2_LIBRARY}")
endif()
find_package(lcm 1.5 REQUIRED CONFIG)
include(${LCM_USE_FILE})

find_program(AMB_YOSYS yosys REQUIRED)
find_program(AMB_IVERILOG iverilog)
