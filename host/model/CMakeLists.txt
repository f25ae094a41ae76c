# amb_model: the one reader of gen's artefacts (build/model): the plant files (plant.json,
# force_field.json, bench_plant.json), the controller files (controller.json, actuator.json's
# inverse tables, controller_schedule/schedule.json), the HDL program images (program.json +
# .memh) and the bench's model bundle. Every error is model::ModelError (file, key, problem, fix;
# one line). JSON stays inside: the headers expose plain structs. Headers: "model/<name>.h".
add_library(amb_model STATIC
  json_file.cpp
  plant_model.cpp
  controller_model.cpp
  program_image.cpp
  bundle.cpp)
target_include_directories(amb_model PUBLIC "${CMAKE_SOURCE_DIR}/host")
# amb_golden: the .memh reader (golden/mac_engine_model.h); plant/model.h is a header of types.
target_link_libraries(amb_model PUBLIC Eigen3::Eigen amb_golden PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(amb_model PRIVATE -Wall -Wextra)
# Position-independent: the FMUs' shared libraries (host/fmi) link it (it reads files; no hot path).
set_target_properties(amb_model PROPERTIES POSITION_INDEPENDENT_CODE ON)
