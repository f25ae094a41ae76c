#include "model/bundle.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

namespace amb::model {

std::shared_ptr<const ModelBundle> ModelBundle::load(const std::string& model_dir, const std::string& plant_json) {
  std::error_code ec;  // the overload that does not throw: a name too long, a loop of links, no permission
  if (!std::filesystem::is_directory(model_dir, ec))
    throw ModelError(model_dir, "<folder>",
                     ec && ec != std::errc::no_such_file_or_directory ? "not a model folder: " + ec.message()
                                                                      : "no such model folder",
                     "build it: cmake --build build --target model, or give --model DIR");
  std::shared_ptr<ModelBundle> b(new ModelBundle());
  b->dir_ = model_dir;
  const std::filesystem::path d(model_dir);
  b->plant_ = load_plant_model(d / plant_json, d / "force_field.json", d / "bench_plant.json");
  return b;
}

const ControllerFile& ModelBundle::controller_file(const std::string& design_dir) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  const std::string path = design(design_dir) + "/controller.json";
  auto& slot = files_[path];
  if (!slot) slot = std::make_unique<ControllerFile>(ControllerFile::read(path));
  return *slot;
}

const std::vector<std::string>& ModelBundle::variants() const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  if (!variants_) variants_ = std::make_unique<std::vector<std::string>>(controller_file().variants());
  return *variants_;
}

const ControllerSystem& ModelBundle::system(const std::string& variant, const std::string& design_dir) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  auto& slot = systems_[{design(design_dir), variant}];
  if (!slot) slot = std::make_unique<ControllerSystem>(controller_file(design_dir).system(variant));
  return *slot;
}

const std::vector<double>& ModelBundle::state_scale(const std::string& variant, const std::string& design_dir) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  auto& slot = scales_[{design(design_dir), variant}];
  if (!slot) slot = std::make_unique<std::vector<double>>(controller_file(design_dir).state_scale(variant));
  return *slot;
}

const std::vector<ScheduledDesign>& ModelBundle::designs(const std::string& variant) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  auto& slot = designs_[variant];
  if (!slot) {
    std::vector<ScheduledDesign> d = read_controller_schedule(dir_, variant);
    if (d.empty()) d.push_back({0.0, dir_});  // no schedule: controller.json, designed at 0 rpm
    std::stable_sort(d.begin(), d.end(),
                     [](const ScheduledDesign& a, const ScheduledDesign& b) { return a.speed_rpm < b.speed_rpm; });
    slot = std::make_unique<std::vector<ScheduledDesign>>(std::move(d));
  }
  return *slot;
}

const InverseTableData& ModelBundle::inverse_table(InverseMethod method) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  auto& slot = tables_[method];
  if (!slot) slot = std::make_unique<InverseTableData>(read_inverse_table(dir_ + "/actuator.json", method));
  return *slot;
}

std::shared_ptr<const ControllerProgram> ModelBundle::controller_program(const std::string& variant, int lanes,
                                                                         const std::string& design_dir) const {
  std::lock_guard<std::recursive_mutex> lock(mutex_);
  const std::string dir = controller_program_dir(design(design_dir), variant, lanes);
  auto& slot = programs_[dir];
  if (!slot) slot = std::make_shared<const ControllerProgram>(read_controller_program(dir, lanes));
  return slot;
}

}  // namespace amb::model
