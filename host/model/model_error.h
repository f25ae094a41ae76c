// The one error of the model artefacts (host/model): a file that is missing, is not JSON, lacks a
// key, holds a value of the wrong kind or size, or disagrees with another artefact. what() is one
// line, "<file>: <key>: <problem> (<fix>)"; the parts are kept for callers that want them.
#pragma once

#include <stdexcept>
#include <string>

namespace amb::model {

class ModelError : public std::runtime_error {
 public:
  ModelError(std::string file, std::string key, std::string problem, std::string fix)
      : std::runtime_error(one_line(file + ": " + key + ": " + problem + " (" + fix + ")")),
        file_(std::move(file)), key_(std::move(key)), problem_(std::move(problem)), fix_(std::move(fix)) {}

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }       // dotted path in the file, or <file>, <syntax>, <root>
  const std::string& problem() const { return problem_; }
  const std::string& fix() const { return fix_; }

 private:
  static std::string one_line(std::string s) {
    for (char& c : s)
      if (c == '\n' || c == '\r') c = ' ';
    return s;
  }
  std::string file_, key_, problem_, fix_;
};

// The fixes the messages name.
inline constexpr const char* kRegenerate = "regenerate it: cmake --build build --target model";
inline constexpr const char* kRunGen = "run python -m gen build";

}  // namespace amb::model
