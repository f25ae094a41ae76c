// Bad input to the C++ loaders, randomized with a fixed seed (docs/guarantees.md).
//
// The real build/model/plant.json, force_field.json, bench_plant.json (amb::model::load_plant_model,
// ModelError), controller.json and actuator.json (amb::controller::FloatController::load, ConfigError)
// and the .memh images (amb::golden: read_memh, MacEngineModel::load_program_memh,
// BilinearModel/QuadraticModel::load, std::runtime_error) are corrupted one way at a time:
//
//   truncate    cut at a random byte (before the closing brace)
//   delete      a key or an array entry the loader reads
//   retype      a node replaced by one of another JSON type (null, bool, number, string, array, object)
//   length      an array the loader sizes one entry longer or shorter
//   nan         a number replaced by "NaN" / "Infinity" / null, a bare NaN / -Infinity token (Python's
//               json writes those), or 1e999 (overflows a double)
//   huge        an array replaced by 2 x 10^5 entries; and sizes that ask for 10^5 x 10^5 matrices
//               (states / force-field counts) with a file of a few hundred kB
//
// Every case must throw the loader's error type with a one-line message naming the file and the
// key (or <syntax> for text that is not JSON); none may crash (another exception, a signal) or hang
// (ctest TIMEOUT). The key named is checked against the one corrupted: the same, inside it or its
// parent ("names the key"), or - for changes of an array length, which other keys are sized by -
// a key of the same file ("names a key sized by it"). Counts are printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "controller/float_controller.h"
#include "golden/interp_model.h"
#include "golden/mac_engine_model.h"
#include "model/plant_model.h"
#include "plant/model.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr uint64_t kSeed = 20260707;   // fixed: the same cases every run
constexpr int kCasesPerFamily = 15;    // per file and family
// scripts/sanitize.sh sets AMB_TEST_FRACTION=0.2: the instrumented build runs ~5x slower, and a
// fifth of the cases still reach every family and loader path (the counts are printed).
int cases_per_family() {
  const char* f = std::getenv("AMB_TEST_FRACTION");
  const double fraction = f ? std::clamp(std::atof(f), 0.01, 1.0) : 1.0;
  return std::max(1, static_cast<int>(std::lround(kCasesPerFamily * fraction)));
}
constexpr int kHugeArray = 200000;     // entries of a "huge" array (the real ones have at most 221)

fs::path model_dir() {
  if (const char* env = std::getenv("AMB_MODEL_DIR")) return env;
  return AMB_MODEL_DIR;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// ------------------------------------------------------------------------------------ documents
// A JSON file and what its loader reads of it.
struct Target {
  std::string file;                         // in the model folder
  std::vector<std::string> read;            // JSON pointers of the parts the loader reads
  std::vector<std::string> free_length;     // arrays of any length (an entry more or less is valid)
  std::vector<std::string> optional;        // keys the loader documents as optional
  std::vector<std::string> no_node;         // families with no node to corrupt in this file (checked)
};

// Loader notation of a pointer: keys joined by '.', array indices as [n] ("modal.mass[3][4]").
std::string key_name(const json& doc, const json::json_pointer& ptr) {
  std::string out;
  const json* node = &doc;
  std::string text = ptr.to_string();
  std::vector<std::string> tokens;
  for (size_t start = 1; start <= text.size() && !text.empty();) {
    size_t end = text.find('/', start);
    if (end == std::string::npos) end = text.size();
    tokens.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  for (const std::string& t : tokens) {
    if (node->is_array()) {
      out += "[" + t + "]";
      node = &(*node)[static_cast<size_t>(std::stoul(t))];
    } else {
      out += (out.empty() ? "" : ".") + t;
      node = &(*node)[t];
    }
  }
  return out;
}

bool under(const std::string& ptr, const std::string& prefix) {
  return ptr.compare(0, prefix.size(), prefix) == 0 && (ptr.size() == prefix.size() || ptr[prefix.size()] == '/');
}

void walk(const json& node, const json::json_pointer& at, std::vector<json::json_pointer>& out) {
  if (node.is_object()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const json::json_pointer child = at / it.key();
      out.push_back(child);
      walk(*it, child, out);
    }
  } else if (node.is_array()) {
    for (size_t n = 0; n < node.size(); ++n) {
      const json::json_pointer child = at / n;
      out.push_back(child);
      walk(node[n], child, out);
    }
  }
}

// Python writes a non-finite float as a bare token; put one in where the placeholder string is.
std::string bare(const std::string& dumped, const std::string& placeholder, const std::string& token) {
  const std::string quoted = "\"" + placeholder + "\"";
  const size_t at = dumped.find(quoted);
  if (at == std::string::npos) return dumped;
  return dumped.substr(0, at) + token + dumped.substr(at + quoted.size());
}

struct Case {
  std::string family;
  std::string description;
  std::string text;
  std::string key;       // loader notation of the corrupted node ("" for text damage)
  bool sizes_others;     // the change is of an array length other keys depend on
};

class Corruptor {
 public:
  Corruptor(const Target& target, const std::string& text, uint64_t seed)
      : target_(target), text_(text), doc_(json::parse(text)), rng_(seed) {
    std::vector<json::json_pointer> all;
    walk(doc_, json::json_pointer(), all);
    for (const std::string& prefix : target.read) {
      std::vector<json::json_pointer> group;
      for (const auto& p : all)
        if (under(p.to_string(), prefix)) group.push_back(p);
      if (group.empty()) ADD_FAILURE() << target.file << ": " << prefix << " is not in the file";
      Group g;
      for (const auto& p : group) {
        g.all.push_back(p);
        if (doc_.at(p).is_array()) g.arrays.push_back(p);
        if (doc_.at(p).is_number()) g.numbers.push_back(p);
      }
      groups_.push_back(g);
    }
  }

  // One case of the family; nullopt if the file has no node it applies to (bench_plant.json has
  // no array of fixed length).
  std::optional<Case> make(const std::string& family) {
    if (family == "truncate") return truncate();
    const int kind = family == "length" || family == "huge" ? 1 : family == "nan" ? 2 : 0;
    for (int attempt = 0; attempt < 1000; ++attempt) {
      const json::json_pointer p = pick(kind);
      Case c;
      if (family == "delete" ? del(p, c) : family == "retype" ? retype(p, c) : family == "length" ? length(p, c)
                               : family == "nan"  ? nan(p, c)
                                                  : huge(p, c))
        return c;
    }
    return std::nullopt;
  }

 private:
  // A read part (uniformly), then a node in it: any (kind 0), an array (1) or a number (2).
  json::json_pointer pick(int kind) {
    std::vector<const std::vector<json::json_pointer>*> lists;
    for (const Group& g : groups_) {
      const auto& l = kind == 1 ? g.arrays : kind == 2 ? g.numbers : g.all;
      if (!l.empty()) lists.push_back(&l);
    }
    const auto& list = *lists[uniform(lists.size())];
    return list[uniform(list.size())];
  }
  size_t uniform(size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng_); }

  bool free_length(const json::json_pointer& array) const {
    for (const auto& f : target_.free_length)
      if (array.to_string() == f) return true;
    return false;
  }

  Case truncate() {
    const size_t last = text_.rfind('}');
    const size_t cut = uniform(last);
    return {"truncate", "cut at byte " + std::to_string(cut) + " of " + std::to_string(text_.size()),
            text_.substr(0, cut), "", false};
  }

  bool del(const json::json_pointer& p, Case& c) {
    const json::json_pointer parent = p.parent_pointer();
    const bool in_array = doc_.at(parent).is_array();
    if (in_array && free_length(parent)) return false;
    for (const auto& o : target_.optional)
      if (p.to_string() == o) return false;
    json d = doc_;
    if (in_array) d.at(parent).erase(static_cast<size_t>(std::stoul(p.back())));
    else d.at(parent).erase(p.back());
    c = {"delete", "delete " + p.to_string(), d.dump(), key_name(doc_, p), in_array};
    return true;
  }

  bool retype(const json::json_pointer& p, Case& c) {
    const json& v = doc_.at(p);
    std::vector<json> others;
    for (const json& o : {json(nullptr), json(true), json(1.5), json("x"), json::array(), json::object()}) {
      const bool same = (o.is_number() && v.is_number()) || o.type() == v.type();
      if (!same) others.push_back(o);
    }
    const json& o = others[uniform(others.size())];
    json d = doc_;
    d.at(p) = o;
    c = {"retype", "retype " + p.to_string() + " " + std::string(v.type_name()) + " -> " + o.dump(), d.dump(),
         key_name(doc_, p), false};
    return true;
  }

  bool length(const json::json_pointer& p, Case& c) {
    if (!doc_.at(p).is_array() || free_length(p) || doc_.at(p).empty()) return false;
    json d = doc_;
    json& a = d.at(p);
    const bool longer = uniform(2) == 0;
    if (longer) a.push_back(a.back());
    else a.erase(a.size() - 1);
    c = {"length", std::string(longer ? "append to " : "drop the last of ") + p.to_string(), d.dump(),
         key_name(doc_, p), true};
    return true;
  }

  bool nan(const json::json_pointer& p, Case& c) {
    if (!doc_.at(p).is_number()) return false;
    static const std::vector<std::string> kinds = {"\"NaN\"", "\"Infinity\"", "null", "NaN", "-Infinity", "1e999"};
    const std::string kind = kinds[uniform(kinds.size())];
    json d = doc_;
    std::string text;
    if (kind[0] == '"' || kind == "null") {
      d.at(p) = json::parse(kind);
      text = d.dump();
    } else {
      d.at(p) = "@@placeholder@@";
      text = bare(d.dump(), "@@placeholder@@", kind);
    }
    c = {"nan", p.to_string() + " -> " + kind, text, key_name(doc_, p), false};
    return true;
  }

  bool huge(const json::json_pointer& p, Case& c) {
    if (!doc_.at(p).is_array() || doc_.at(p).empty()) return false;
    json d = doc_;
    const json first = doc_.at(p).front();
    json big = json::array();
    const bool scalar = !first.is_array() && !first.is_object();
    for (int n = 0; n < kHugeArray; ++n) big.push_back(scalar ? first : json::array());
    d.at(p) = std::move(big);
    c = {"huge", p.to_string() + " -> " + std::to_string(kHugeArray) + " " + (scalar ? "copies of its first entry" : "empty rows"), d.dump(),
         key_name(doc_, p), true};
    return true;
  }

  const Target& target_;
  std::string text_;
  json doc_;
  std::mt19937_64 rng_;
  struct Group {
    std::vector<json::json_pointer> all, arrays, numbers;
  };
  std::vector<Group> groups_;
};

// -------------------------------------------------------------------------------------- loading
// Outcome of one load: the loader's error (message) or a failure description.
struct Outcome {
  bool threw_loader_error = false;
  std::string message;
  std::string failure;   // non-empty: crash-like (another exception) or accepted
};

template <typename Error>
Outcome run_loader(const std::function<void()>& load) {
  Outcome o;
  try {
    load();
    o.failure = "accepted without an error";
  } catch (const Error& err) {
    o.threw_loader_error = true;
    o.message = err.what();
  } catch (const std::exception& err) {
    o.failure = std::string("threw another exception: ") + typeid(err).name() + ": " + err.what();
  }
  return o;
}

// The key part of "FILE: KEY: problem"; "" if the message does not start with FILE.
std::string message_key(const std::string& message, const std::string& file) {
  if (message.compare(0, file.size() + 2, file + ": ") != 0) return "";
  const size_t start = file.size() + 2;
  const size_t end = message.find(": ", start);
  return end == std::string::npos ? "" : message.substr(start, end - start);
}

bool prefix_of(const std::string& a, const std::string& b) {   // a is b or an ancestor of b
  return b.compare(0, a.size(), a) == 0 && (b.size() == a.size() || b[a.size()] == '.' || b[a.size()] == '[');
}

struct Tally {
  std::map<std::string, int> counts;   // "file family outcome" -> n
  void add(const std::string& k) { ++counts[k]; }
};
Tally& tally() {
  static Tally t;
  return t;
}

// A scratch copy of the model folder (the files the loaders read together).
class ScratchModel {
 public:
  ScratchModel() {
    dir_ = fs::temp_directory_path() / ("amb_fuzz_model_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    for (const char* name : {"plant.json", "force_field.json", "bench_plant.json", "controller.json", "actuator.json"})
      fs::copy_file(model_dir() / name, dir_ / name, fs::copy_options::overwrite_existing);
  }
  ~ScratchModel() { fs::remove_all(dir_); }
  const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

// Runs every family on one file and checks each case.
void fuzz_file(const Target& target, const std::function<Outcome(const ScratchModel&)>& load, uint64_t seed,
               int per_family = cases_per_family()) {
  ScratchModel scratch;
  const fs::path path = scratch.dir() / target.file;
  const std::string original = read_text(path);
  Corruptor corruptor(target, original, seed);
  const auto start = std::chrono::steady_clock::now();
  int named = 0, sized = 0, syntax = 0, cases = 0, refused = 0;
  for (const std::string family : {"truncate", "delete", "retype", "length", "nan", "huge"}) {
    for (int n = 0; n < per_family; ++n) {
      const std::optional<Case> made = corruptor.make(family);
      const bool stated = std::find(target.no_node.begin(), target.no_node.end(), family) != target.no_node.end();
      if (!made) {
        std::cout << "  " << target.file << ": no node for " << family << (stated ? " (stated)" : "") << "\n";
        // a family that finds nothing to corrupt would pass on zero cases
        EXPECT_TRUE(stated) << target.file << ": no node for the family " << family
                            << " (the file changed? state it in the target's no_node)";
        break;
      }
      EXPECT_FALSE(stated) << target.file << ": the family " << family << " is stated to have no node, but has";
      const Case& c = *made;
      write_text(path, c.text);
      const Outcome o = load(scratch);
      ++cases;
      const std::string where = target.file + " " + c.family + " (" + c.description + ")";
      if (!o.threw_loader_error) {
        ADD_FAILURE() << where << ": " << o.failure;
        continue;
      }
      ++refused;
      EXPECT_EQ(o.message.find('\n'), std::string::npos) << where << ": not one line: " << o.message;
      const std::string key = message_key(o.message, path.string());
      EXPECT_FALSE(key.empty()) << where << ": the message does not start with the file and a key: " << o.message;
      if (c.key.empty() || key == "<syntax>") {
        // text that is no longer JSON
        EXPECT_TRUE(key == "<syntax>" || c.family != "truncate") << where << ": " << o.message;
        EXPECT_TRUE(c.family == "truncate" || c.family == "nan") << where << ": <syntax> for valid JSON: " << o.message;
        ++syntax;
      } else if (prefix_of(key, c.key) || prefix_of(c.key, key)) {
        ++named;
      } else if (c.sizes_others) {
        ++sized;   // e.g. modal.plane one shorter: "modal.kind: has 16 entries, expected 15"
      } else {
        ADD_FAILURE() << where << ": names " << key << ", not " << c.key << ": " << o.message;
      }
      tally().add(target.file + " " + c.family);
    }
  }
  write_text(path, original);
  const int families = 6 - static_cast<int>(target.no_node.size());
  EXPECT_GE(cases, families * per_family) << target.file << ": fewer cases than " << families << " families x "
                                          << per_family;
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "  " << target.file << ": " << cases << " corrupted files, " << refused
            << " refused with the loader's error: " << named << " name the key (or its parent), " << sized << " a key sized by it, " << syntax
            << " <syntax>; " << seconds << " s\n";
}

// ----------------------------------------------------------------------------------- the targets
const Target kPlant{"plant.json",
                    {"/ts_s", "/clock_hz", "/speed_rpm", "/bases/position_m", "/bases/current_a", "/bases/force_n",
                     "/stations", "/modal/plane", "/modal/kind", "/modal/frequency_hz", "/modal/damping_ratio",
                     "/modal/mass", "/modal/damping", "/modal/gyroscopic", "/modal/stiffness", "/modal/shapes",
                     "/actuator/current_stiffness", "/actuator/position_stiffness", "/actuator/bias_current_a",
                     "/actuator/current_loop", "/sensor_filter"},
                    {},
                    {},
                    {}};
const Target kForceField{"force_field.json",
                         {"/current_a", "/position_m", "/force_n", "/modulation_delay_s", "/air_gap_m",
                          "/bases/position_m", "/bases/current_a"},
                         {},
                         {},
                         {}};
const Target kBench{"bench_plant.json",
                    {"/integration", "/noise", "/adc", "/dac", "/current_loop/modulation_delay", "/touchdown",
                     "/gravity", "/unbalance"},
                    {"/unbalance"},
                    {},
                    {"length"}};   // no array of fixed length
const Target kController{"controller.json",
                         {"/variants", "/rigid/states", "/rigid/inputs", "/rigid/outputs", "/rigid/A", "/rigid/B",
                          "/rigid/C", "/rigid/D", "/rigid/ts_s", "/flexible_compensated/states",
                          "/flexible_compensated/outputs", "/flexible_compensated/A", "/flexible_compensated/C",
                          "/flexible_compensated/D", "/flexible_compensated/ts_s"},
                         {"/variants"},
                         {"/variants"},   // without it: every object with A, B, C, D (variant_names)
                         {}};
const Target kActuator{"actuator.json",
                       {"/tables/output_limit_pu", "/tables/sum_of_areas/x_breaks", "/tables/sum_of_areas/f_breaks",
                        "/tables/sum_of_areas/current", "/tables/quadratic_surface/x_edges",
                        "/tables/quadratic_surface/f_edges", "/tables/quadratic_surface/coeffs"},
                       {},
                       {},
                       {}};

Outcome load_plant(const ScratchModel& s) {
  return run_loader<amb::model::ModelError>([&] { amb::model::load_plant_model(s.dir()); });
}

// Every variant of controller.json's list, the compensated ones with both inverse tables.
Outcome load_controllers(const ScratchModel& s) {
  return run_loader<amb::model::ModelError>([&] {
    const std::string dir = s.dir().string();
    const auto names = amb::controller::variant_names(dir + "/controller.json");
    if (names.empty()) throw std::logic_error("no variant loaded");
    for (const std::string& v : names) {
      const auto c = amb::controller::FloatController::load(dir, v, amb::controller::InverseMethod::kSumOfAreas);
      if (c.compensated())
        amb::controller::FloatController::load(dir, v, amb::controller::InverseMethod::kQuadratic);
    }
  });
}

TEST(FuzzJson, PlantJson) { fuzz_file(kPlant, load_plant, kSeed); }
TEST(FuzzJson, ForceFieldJson) { fuzz_file(kForceField, load_plant, kSeed + 1); }
TEST(FuzzJson, BenchPlantJson) { fuzz_file(kBench, load_plant, kSeed + 2); }
TEST(FuzzJson, ControllerJson) { fuzz_file(kController, load_controllers, kSeed + 3); }
TEST(FuzzJson, ActuatorJsonInverseTables) { fuzz_file(kActuator, load_controllers, kSeed + 4); }

// Sizes that ask for a 10^5 x 10^5 matrix (80 GB) from a file of a few hundred kB: the loader
// must refuse it before allocating (a std::bad_alloc, or under AddressSanitizer an abort, otherwise).
TEST(FuzzJson, HugeSizesAreRefusedBeforeAllocating) {
  ScratchModel s;
  constexpr int kHuge = 100000;
  {
    json d = json::parse(read_text(s.dir() / "force_field.json"));
    d["current_a"]["count"] = kHuge;
    d["position_m"]["count"] = kHuge;
    d["force_n"] = json::array();
    for (int n = 0; n < kHuge; ++n) d["force_n"].push_back(json::array());
    write_text(s.dir() / "force_field.json", d.dump());
    const Outcome o = load_plant(s);
    EXPECT_TRUE(o.threw_loader_error) << "force_field.json with 10^5 x 10^5 counts: " << o.failure;
    std::cout << "  force_field.json, counts 10^5 x 10^5: " << (o.message.empty() ? o.failure : o.message) << "\n";
    fs::copy_file(model_dir() / "force_field.json", s.dir() / "force_field.json", fs::copy_options::overwrite_existing);
  }
  {
    json d = json::parse(read_text(s.dir() / "controller.json"));
    json& v = d["rigid"];
    v["states"] = json::array();
    v["A"] = json::array();
    for (int n = 0; n < kHuge; ++n) {
      v["states"].push_back("s");
      v["A"].push_back(json::array());
    }
    write_text(s.dir() / "controller.json", d.dump());
    const Outcome o = load_controllers(s);
    EXPECT_TRUE(o.threw_loader_error) << "controller.json with 10^5 states: " << o.failure;
    std::cout << "  controller.json, 10^5 states: " << (o.message.empty() ? o.failure : o.message) << "\n";
  }
  {
    json d = json::parse(read_text(model_dir() / "plant.json"));
    json& m = d["modal"];
    for (const char* key : {"plane", "kind", "frequency_hz", "damping_ratio", "mass"}) m[key] = json::array();
    for (int n = 0; n < kHuge; ++n) {
      m["plane"].push_back("x");
      m["kind"].push_back("rigid");
      m["frequency_hz"].push_back(0.0);
      m["damping_ratio"].push_back(0.0);
      m["mass"].push_back(json::array());
    }
    write_text(s.dir() / "plant.json", d.dump());
    const Outcome o = load_plant(s);
    EXPECT_TRUE(o.threw_loader_error) << "plant.json with 10^5 modes: " << o.failure;
    std::cout << "  plant.json, 10^5 modes: " << (o.message.empty() ? o.failure : o.message) << "\n";
  }
}

// ------------------------------------------------------------------------------------ .memh images
// The golden models' readers: one hex word a line ([0-9a-f], `//` comments), exactly `depth` words
// of at most `bits` bits; anything else throws std::runtime_error naming the file and the line.
struct MemhCase {
  std::string description, text;
};

std::vector<MemhCase> memh_cases(const std::string& original, int bits, uint64_t seed, int count) {
  std::mt19937_64 rng(seed);
  std::vector<std::string> lines;
  std::istringstream in(original);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  const auto join = [](const std::vector<std::string>& ls) {
    std::string out;
    for (const auto& l : ls) out += l + "\n";
    return out;
  };
  const auto uniform = [&](size_t n) { return std::uniform_int_distribution<size_t>(0, n - 1)(rng); };
  const int digits = (bits + 3) / 4;
  std::vector<MemhCase> out;
  for (int n = 0; n < count; ++n) {
    std::vector<std::string> ls = lines;
    const size_t at = uniform(ls.size());
    std::string d;
    switch (n % 8) {
      case 0: ls.erase(ls.begin() + static_cast<long>(at)); d = "one word fewer"; break;
      case 1: ls.insert(ls.begin() + static_cast<long>(at), ls[at]); d = "one word more"; break;
      case 2: ls[at] = "1" + std::string(static_cast<size_t>(digits), '0'); d = "a word wider than " + std::to_string(bits) + " bits"; break;
      case 3: ls[at][uniform(ls[at].size())] = "gxz!-+"[uniform(6)]; d = "a bad hex digit"; break;
      case 4: ls[at] = ls[at] + " " + ls[at]; d = "two words on a line"; break;
      case 5: ls[at] = "0x" + ls[at]; d = "a 0x prefix ($readmemh reads x as an unknown digit)"; break;
      case 6: ls[at] = "-" + ls[at]; d = "a sign"; break;
      default: {
        std::string junk;
        for (size_t k = 0, len = 1 + uniform(64); k < len; ++k) junk += static_cast<char>(uniform(256));
        if (junk.find_first_not_of("0123456789abcdefABCDEF \t\r\n") == std::string::npos) junk += "g";  // not a word
        ls[at] = junk;
        d = "random bytes";
      }
    }
    out.push_back({d + " at line " + std::to_string(at + 1), join(ls)});
  }
  return out;
}

void fuzz_memh(const std::string& relative, int bits, const std::function<void(const std::string&)>& load,
               uint64_t seed) {
  ScratchModel scratch;
  const fs::path src = model_dir() / relative;
  const fs::path dir = scratch.dir() / "memh" / fs::path(relative).parent_path();
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(src.parent_path()))
    if (e.path().extension() == ".memh") fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
  const fs::path path = dir / src.filename();
  const std::string original = read_text(path);
  ASSERT_NO_THROW(load(path.string())) << relative << " as generated";
  int refused = 0;
  for (const MemhCase& c : memh_cases(original, bits, seed, 40)) {
    write_text(path, c.text);
    try {
      load(path.string());
      // a random junk line can by chance be a valid word: then the image is valid and must load
      ADD_FAILURE() << relative << " (" << c.description << "): accepted";
    } catch (const std::runtime_error& err) {
      const std::string what = err.what();
      EXPECT_EQ(what.rfind(path.string(), 0), 0u) << relative << " (" << c.description << "): " << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << relative << " (" << c.description << "): " << what;
      ++refused;
    } catch (const std::exception& err) {
      ADD_FAILURE() << relative << " (" << c.description << "): another exception: " << err.what();
    }
  }
  std::cout << "  " << relative << ": " << refused << " of 40 corrupted images refused with std::runtime_error\n";
  tally().counts[relative + " memh"] += 40;
}

TEST(FuzzMemh, BilinearRows) {
  fuzz_memh("interp/bilinear/rows_even.memh", amb::golden::kInterpEntryBits,
            [](const std::string& p) { amb::golden::BilinearModel::load(fs::path(p).parent_path().string()); }, kSeed + 5);
}
TEST(FuzzMemh, QuadraticGeometry) {
  fuzz_memh("interp/quadratic/geometry.memh", 24,
            [](const std::string& p) { amb::golden::QuadraticModel::load(fs::path(p).parent_path().string()); }, kSeed + 6);
}
TEST(FuzzMemh, MacEngineProgram) {
  const amb::golden::MacLayout layout{1, 1024, 7};
  fuzz_memh("plant_emulator/lanes1/prog_lane0.memh", layout.instruction_bits(),
            [&](const std::string& p) {
              amb::golden::MacEngineModel m(layout);
              m.load_program_memh(0, p);
            },
            kSeed + 7);
}

TEST(FuzzSummary, Counts) {
  int total = 0;
  for (const auto& [k, n] : tally().counts) total += n;
  std::cout << "  C++ loader fuzz: " << total << " corrupted inputs tried (seed " << kSeed << ")\n";
  for (const auto& [k, n] : tally().counts) std::cout << "    " << k << ": " << n << "\n";
  EXPECT_GT(total, 0);
}

}  // namespace
