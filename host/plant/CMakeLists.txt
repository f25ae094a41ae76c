# amb_plant: the nonlinear flexible-rotor plant (C++17, Eigen; no Verilator or LCM here). Its
# model files are read by host/model (model/plant_model.h); plant/model.h holds the types.
# Headers are included as "plant/<name>.h".
set(amb_plant_sources
  block_product.cpp
  converter.cpp
  plant.cpp
  plant_rk4.cpp
  plant_transition.cpp
  touchdown.cpp)
# amb_plant: the bench's; amb_plant_pic: the same sources compiled as position-independent code
# for the plant FMU's shared library (host/fmi), so the bench's hot path keeps its code.
foreach(lib amb_plant amb_plant_pic)
  add_library(${lib} STATIC ${amb_plant_sources})
  target_include_directories(${lib} PUBLIC "${CMAKE_SOURCE_DIR}/host")
  target_link_libraries(${lib} PUBLIC Eigen3::Eigen amb_golden amb_model)
  target_compile_options(${lib} PRIVATE -Wall -Wextra)
endforeach()
set_target_properties(amb_plant_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
