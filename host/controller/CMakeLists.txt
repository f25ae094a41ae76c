# amb_controller_ref: the float reference of the FPGA controller (namespace amb::controller): the
# same discrete controller variants as hdl/amb_controller.sv, in double, from
# build/model/controller.json (+ the float inverse tables of build/model/actuator.json).
# The files are read by host/model (amb_model). Headers are included as "controller/<name>.h".
add_library(amb_controller_ref STATIC float_controller.cpp)
target_include_directories(amb_controller_ref PUBLIC "${CMAKE_SOURCE_DIR}/host")
target_link_libraries(amb_controller_ref PUBLIC Eigen3::Eigen amb_model)
target_compile_options(amb_controller_ref PRIVATE -Wall -Wextra)
