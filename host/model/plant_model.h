// The plant artefacts (plant.json or plant_full.json, force_field.json, bench_plant.json) read into
// plant::PlantModel (plant/model.h). Errors: ModelError, "<file>: <key>: <problem> (<fix>)".
#pragma once

#include <filesystem>

#include "model/model_error.h"
#include "plant/model.h"

namespace amb::model {

// plant.json, force_field.json and bench_plant.json of the model folder (build/model).
plant::PlantModel load_plant_model(const std::filesystem::path& model_dir);
plant::PlantModel load_plant_model(const std::filesystem::path& plant_json, const std::filesystem::path& force_field_json,
                                   const std::filesystem::path& bench_plant_json);

}  // namespace amb::model
