// The model folder (build/model, or --model DIR) as the bench uses it: loaded once per job, in
// request resolution (bench/request.h), and passed down to the runs. It holds the plant model and
// reads every other artefact at most once, when first asked (so a run reads what it uses, and a
// file no run needs is never opened): each design's controller.json (parsed once, its systems
// and state scales), the speed schedule, the float inverse tables, the HDL program images.
//
// Errors: ModelError (model/model_error.h), from the call that first reads the file.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "model/controller_model.h"
#include "model/model_error.h"
#include "model/plant_model.h"
#include "model/program_image.h"

namespace amb::model {

class ModelBundle {
 public:
  // <model_dir>/<plant_json> (plant.json, or plant_full.json: every bending mode below 10 kHz),
  // force_field.json and bench_plant.json. ModelError if the folder or a file is missing or bad.
  static std::shared_ptr<const ModelBundle> load(const std::string& model_dir,
                                                 const std::string& plant_json = "plant.json");

  const std::string& dir() const { return dir_; }
  const plant::PlantModel& plant() const { return plant_; }

  // <design_dir>/controller.json, parsed on first use ("" = dir()).
  const ControllerFile& controller_file(const std::string& design_dir = "") const;
  // The variants of dir()'s controller.json.
  const std::vector<std::string>& variants() const;
  // A variant's system of a design's controller.json ("" = dir()), checked on first use.
  const ControllerSystem& system(const std::string& variant, const std::string& design_dir = "") const;
  bool compensated(const std::string& variant) const { return system(variant).compensated(); }
  const std::vector<double>& state_scale(const std::string& variant, const std::string& design_dir) const;

  // Every design of `variant` ascending in speed: controller_schedule/schedule.json, or without it
  // the one design of controller.json at 0 rpm (dir()).
  const std::vector<ScheduledDesign>& designs(const std::string& variant) const;

  // actuator.json's float inverse table of `method`.
  const InverseTableData& inverse_table(InverseMethod method) const;

  // The HDL program image of `variant` for `lanes` MAC lanes of a design's folder ("" = dir()):
  // <design>/controller/<variant>/lanes<N>.
  std::shared_ptr<const ControllerProgram> controller_program(const std::string& variant, int lanes,
                                                              const std::string& design_dir = "") const;
  // <dir>/interp: the interpolator tables the Verilated controller reads at construction.
  std::string interp_dir() const { return dir_ + "/interp"; }

 private:
  ModelBundle() = default;
  const std::string& design(const std::string& design_dir) const { return design_dir.empty() ? dir_ : design_dir; }

  std::string dir_;
  plant::PlantModel plant_;
  mutable std::recursive_mutex mutex_;
  mutable std::map<std::string, std::unique_ptr<ControllerFile>> files_;
  mutable std::unique_ptr<std::vector<std::string>> variants_;
  mutable std::map<std::pair<std::string, std::string>, std::unique_ptr<ControllerSystem>> systems_;
  mutable std::map<std::pair<std::string, std::string>, std::unique_ptr<std::vector<double>>> scales_;
  mutable std::map<std::string, std::unique_ptr<std::vector<ScheduledDesign>>> designs_;
  mutable std::map<InverseMethod, std::unique_ptr<InverseTableData>> tables_;
  mutable std::map<std::string, std::shared_ptr<const ControllerProgram>> programs_;
};

}  // namespace amb::model
