// Loading the model files: sizes and the one-line errors of bad files.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unistd.h>

#include "common.h"

namespace {

using amb::model::ModelError;
using nlohmann::json;
namespace fs = std::filesystem;

json read_json(const fs::path& path) {
  std::ifstream in(path);
  return json::parse(in);
}

// A scratch copy of the model folder in which one file is replaced.
class BadModel : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("amb_plant_bad_model_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    for (const char* name : {"plant.json", "force_field.json", "bench_plant.json"})
      fs::copy_file(amb_test::model_dir() / name, dir_ / name, fs::copy_options::overwrite_existing);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const char* name, const std::string& text) {
    std::ofstream out(dir_ / name);
    out << text;
  }

  // The ModelError message of loading the scratch folder (fails the test if it loads).
  std::string load_error() {
    try {
      amb::model::load_plant_model(dir_);
    } catch (const ModelError& err) {
      const std::string what = err.what();
      std::cout << "    ModelError: " << what << "\n";
      EXPECT_EQ(what.find('\n'), std::string::npos) << "the message must be one line";
      return what;
    }
    ADD_FAILURE() << "load_plant_model accepted a bad model";
    return {};
  }

  fs::path dir_;
};

TEST(ModelFiles, LoadsTheGeneratedModel) {
  const auto& m = amb_test::model();
  const json plant = read_json(amb_test::model_dir() / "plant.json");
  EXPECT_EQ(m.n_modes, static_cast<int>(plant["modal"]["plane"].size()));
  EXPECT_EQ(m.n_modes, 16) << "4 rigid + 12 flexible modes (Table IV's plant)";
  int flexible = 0;
  for (const auto& k : m.mode_kind) flexible += k == "flexible";
  EXPECT_EQ(flexible, 12);
  EXPECT_EQ(m.mass.rows(), m.n_modes);
  EXPECT_EQ(m.bearing_shapes.cols(), m.n_modes);
  EXPECT_DOUBLE_EQ(m.ts_s, 50e-6);
  EXPECT_DOUBLE_EQ(m.clock_hz, 100e6);
  EXPECT_GT(m.force_field.current_count, 100);
  EXPECT_EQ(m.force_field.force_n.size(),
            static_cast<size_t>(m.force_field.current_count) * static_cast<size_t>(m.force_field.position_count));
  EXPECT_EQ(m.stations.at("sensor_a"), plant["stations"]["sensor_a"].get<int>());
  // bench_plant.json defaults
  EXPECT_EQ(m.defaults.step_clocks, read_json(amb_test::model_dir() / "bench_plant.json")["integration"]["step_clocks"]);
  EXPECT_EQ(step_method_name(m.defaults.step_method),
            read_json(amb_test::model_dir() / "bench_plant.json")["integration"]["method"].get<std::string>());
  EXPECT_GT(m.defaults.touchdown_clearance_m, 0.0);
  EXPECT_LT(m.defaults.touchdown_clearance_m, m.air_gap_m);
}

TEST_F(BadModel, MissingFileNamesTheFile) {
  fs::remove(dir_ / "force_field.json");
  const std::string what = load_error();
  EXPECT_NE(what.find("force_field.json"), std::string::npos);
  EXPECT_NE(what.find("cannot be read"), std::string::npos);
}

TEST_F(BadModel, MissingKeyNamesTheKey) {
  json plant = read_json(dir_ / "plant.json");
  plant["modal"].erase("damping");
  write("plant.json", plant.dump());
  const std::string what = load_error();
  EXPECT_NE(what.find("plant.json: modal.damping: missing key"), std::string::npos);
  EXPECT_NE(what.find("cmake --build build --target model"), std::string::npos) << "names the fix";
}

TEST_F(BadModel, WrongSizeNamesTheRow) {
  json plant = read_json(dir_ / "plant.json");
  plant["modal"]["stiffness"][3].erase(plant["modal"]["stiffness"][3].size() - 1);
  write("plant.json", plant.dump());
  const std::string what = load_error();
  EXPECT_NE(what.find("modal.stiffness[3]: has 15 entries, expected 16"), std::string::npos);
}

TEST_F(BadModel, WrongShapeLength) {
  json plant = read_json(dir_ / "plant.json");
  plant["modal"]["shapes"]["sensor_b"]["y"].push_back(0.5);
  write("plant.json", plant.dump());
  EXPECT_NE(load_error().find("modal.shapes.sensor_b.y: has 17 entries, expected 16"), std::string::npos);
}

TEST_F(BadModel, NanNamesTheEntry) {
  // Python's json writes NaN as a bare token; place one where a number belongs.
  json plant = read_json(dir_ / "plant.json");
  plant["modal"]["mass"][2][2] = 123456.0e-300;
  std::string text = plant.dump();
  std::ostringstream marker;
  marker << json(123456.0e-300).dump();
  const size_t at = text.find(marker.str());
  ASSERT_NE(at, std::string::npos);
  text.replace(at, marker.str().size(), "NaN");
  write("plant.json", text);
  EXPECT_NE(load_error().find("plant.json: modal.mass[2][2]: is NaN"), std::string::npos);
}

TEST_F(BadModel, NotJson) {
  write("bench_plant.json", "{\"integration\": {\"step_clocks\": 500,");
  const std::string what = load_error();
  EXPECT_NE(what.find("bench_plant.json: <syntax>: not valid JSON"), std::string::npos);
}

TEST_F(BadModel, UnknownIntegrationMethod) {
  json bench = read_json(dir_ / "bench_plant.json");
  bench["integration"]["method"] = "euler";
  write("bench_plant.json", bench.dump());
  const std::string what = load_error();
  std::cout << "    " << what << "\n";
  EXPECT_NE(what.find("integration.method: \"euler\" is not a method (rk4 or transition)"), std::string::npos);
}

TEST_F(BadModel, WrongTypeAndRange) {
  json bench = read_json(dir_ / "bench_plant.json");
  bench["touchdown"]["enabled"] = "yes";
  write("bench_plant.json", bench.dump());
  EXPECT_NE(load_error().find("touchdown.enabled: must be true or false, got string"), std::string::npos);

  bench = read_json(amb_test::model_dir() / "bench_plant.json");
  bench["adc"]["bits"] = 40;
  write("bench_plant.json", bench.dump());
  EXPECT_NE(load_error().find("adc.bits: must be in [2, 24], got 40"), std::string::npos);
}

TEST_F(BadModel, ForceFieldGridOfTheWrongSize) {
  json field = read_json(dir_ / "force_field.json");
  field["force_n"].erase(field["force_n"].size() - 1);
  write("force_field.json", field.dump());
  EXPECT_NE(load_error().find("force_field.json: force_n: has"), std::string::npos);
}

TEST_F(BadModel, FilesFromDifferentBuilds) {
  json field = read_json(dir_ / "force_field.json");
  field["bases"]["position_m"] = field["bases"]["position_m"].get<double>() * 2.0;
  write("force_field.json", field.dump());
  EXPECT_NE(load_error().find("force_field.json: bases: position/current bases differ"), std::string::npos);
}

TEST(PlantOptionsErrors, BadOptionsAreOneLineInvalidArgument) {
  auto expect_error = [](amb::plant::PlantOptions o, const std::string& needle) {
    try {
      amb::plant::Plant plant(amb_test::model(), o);
      ADD_FAILURE() << "accepted bad options (" << needle << ")";
    } catch (const std::invalid_argument& err) {
      std::cout << "    invalid_argument: " << err.what() << "\n";
      EXPECT_NE(std::string(err.what()).find(needle), std::string::npos) << err.what();
      EXPECT_EQ(std::string(err.what()).find('\n'), std::string::npos);
    }
  };
  auto o = amb_test::model().defaults;
  o.step_clocks = 2500;  // 25 us: too long for an accurate RK4 step with the 5 kHz filter
  expect_error(o, "PlantOptions.step_clocks: 2500 clocks");
  o = amb_test::model().defaults;
  o.step_clocks = 300;  // 3 us: the 25 us modulation delay is not a whole number of steps
  expect_error(o, "not a whole number");
  o = amb_test::model().defaults;
  o.touchdown_clearance_m = 2.0 * amb_test::model().air_gap_m;
  expect_error(o, "PlantOptions.touchdown_clearance_m");
  o = amb_test::model().defaults;
  o.unbalance.push_back({"coupling", 1e-4, 0.0});
  expect_error(o, "unknown station \"coupling\"");
  o = amb_test::model().defaults;
  o.adc_range_pu = 2.5;
  expect_error(o, "PlantOptions.adc_range_pu");
}

}  // namespace
