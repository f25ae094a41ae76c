#include "model/program_image.h"

#include "amb_contract.h"
#include "golden/mac_engine_model.h"
#include "model/json_file.h"

namespace amb::model {

namespace {

std::vector<std::string> names(const JsonFile& r, const std::string& key) {
  const Json& v = r.array(r.child(r.root(), "", key), key, -1);
  std::vector<std::string> out;
  for (size_t n = 0; n < v.size(); ++n) out.push_back(r.string(v[n], key + "[" + std::to_string(n) + "]"));
  return out;
}

int count(const JsonFile& r, const std::string& key) {
  return static_cast<int>(r.integer(r.root(), "", key, 0, 1 << 30));
}

}  // namespace

uint64_t ControllerProgram::words() const {
  uint64_t n = 0;
  for (const auto& l : lane_words) n += l.size();
  return n;
}

uint64_t ControllerProgram::word(uint64_t n) const {
  const auto d = static_cast<uint64_t>(depth());
  return lane_words[static_cast<size_t>(n / d)][static_cast<size_t>(n % d)];
}

std::string controller_program_dir(const std::string& model_dir, const std::string& variant, int lanes) {
  return model_dir + "/controller/" + variant + "/lanes" + std::to_string(lanes);
}

ControllerProgram read_controller_program(const std::string& dir, int lanes) {
  const JsonFile r(dir + "/program.json", kRunGen);
  const Json& j = r.root();
  ControllerProgram p;
  p.dir = dir;
  p.variant = j.contains("variant") ? r.string(j.at("variant"), "variant") : r.string(r.child(j, "", "name"), "name");
  p.states = names(r, "states");
  p.inputs = names(r, "inputs");
  p.outputs = names(r, "outputs");
  p.compensated = j.contains("compensated") && r.boolean(j, "", "compensated");
  const int program_lanes = count(r, "lanes");
  const int depth = count(r, "prog_depth");
  if (program_lanes != lanes)
    r.fail("lanes", "a program for " + std::to_string(program_lanes) + " lanes, the model has " + std::to_string(lanes),
           "use the image folder lanes" + std::to_string(lanes) + ", or " + kRunGen);
  const int lane_depth = contract::controller_lane_depth(lanes);  // the lanes share the bank's words
  if (depth != lane_depth)
    r.fail("prog_depth", "program depth " + std::to_string(depth) + " a lane, the " + std::to_string(lanes) +
           "-lane model's PROG_DEPTH is " + std::to_string(lane_depth),
           "config/hardware.toml mac_engine.controller_program_depth; budget.program_depth in config/controller.toml "
           "overrides it for the images");
  for (int lane = 0; lane < lanes; ++lane) {
    const std::string memh = dir + "/prog_lane" + std::to_string(lane) + ".memh";
    try {
      p.lane_words.push_back(golden::read_memh(memh, contract::kInstructionBits, lane_depth));
    } catch (const std::runtime_error& e) {  // golden's message starts with the path
      std::string what = e.what();
      if (what.rfind(memh + ": ", 0) == 0) what = what.substr(memh.size() + 2);
      throw ModelError(memh, "<memh>", what, kRunGen);
    }
  }
  return p;
}

PlantProgram read_plant_program(const std::string& dir, int lanes) {
  const JsonFile r(dir + "/program.json", kRegenerate, JsonFile::NonFinite::kQuote, "missing",
                   "build the model first: cmake --build build --target model; it needs build/model/plant.json "
                   "from gen statespace");
  PlantProgram p;
  p.dir = dir;
  p.states = names(r, "states");
  p.inputs = names(r, "inputs");
  p.outputs = names(r, "outputs");
  const Json& lengths = r.array(r.child(r.root(), "", "lane_lengths"), "lane_lengths", -1);
  for (size_t n = 0; n < lengths.size(); ++n) {
    const std::string at = "lane_lengths[" + std::to_string(n) + "]";
    if (!lengths[n].is_number_integer()) r.fail(at, std::string("must be an integer, got ") + lengths[n].type_name());
    p.lane_lengths.push_back(lengths[n].get<int>());
  }
  p.nonzero_coefficients = count(r, "nonzero_coefficients");
  p.pipeline_overhead = count(r, "pipeline_overhead");
  p.clocks_predicted = count(r, "cycles_predicted");
  p.outputs_ready_clock = count(r, "outputs_ready_cycle");
  p.padding = count(r, "padding");
  if (p.lanes() != lanes)
    r.fail("lane_lengths", "compiled for " + std::to_string(p.lanes()) + " lanes, not " + std::to_string(lanes),
           "use the image folder lanes" + std::to_string(lanes) + ", or " + std::string(kRegenerate));
  return p;
}

}  // namespace amb::model
