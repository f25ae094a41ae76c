// One JSON artefact, read and parsed, with typed accessors whose errors are ModelError naming the
// file, the key path ("modal.mass[3][4]"), the problem and the fix given at construction. Private
// to host/model: the loaders of the room use it, no other code reads JSON artefacts.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/model_error.h"

namespace amb::model {

using Json = nlohmann::json;

// Python's json module writes NaN and +-Infinity as bare tokens, which are not JSON: they become
// strings, so that number() can name the key that holds one.
std::string quote_non_finite(const std::string& text);

class JsonFile {
 public:
  enum class NonFinite { kQuote, kSyntaxError };  // bare NaN / Infinity tokens: a key's problem, or <syntax>
  // Reads and parses `path`; "<file>: cannot be read (file missing?)" and "<syntax>: not valid
  // JSON: ..." otherwise. The root must be an object.
  JsonFile(const std::filesystem::path& path, std::string fix, NonFinite non_finite = NonFinite::kQuote);
  // The same, with the problem for a missing file spelt out (missing_problem).
  JsonFile(const std::filesystem::path& path, std::string fix, NonFinite non_finite, const std::string& missing_problem,
           const std::string& missing_fix);

  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;
  [[noreturn]] void fail(const std::string& key, const std::string& problem, const std::string& fix) const;

  const Json& root() const { return root_; }
  const std::string& file() const { return file_; }
  const std::string& fix() const { return fix_; }

  static std::string join(const std::string& where, const std::string& key) {
    return where.empty() ? key : where + "." + key;
  }
  static std::string format(double x);

  const Json& child(const Json& obj, const std::string& where, const std::string& key) const;
  double number(const Json& v, const std::string& where) const;
  double number(const Json& obj, const std::string& where, const std::string& key) const {
    return number(child(obj, where, key), join(where, key));
  }
  double positive(const Json& obj, const std::string& where, const std::string& key) const;
  double nonnegative(const Json& obj, const std::string& where, const std::string& key) const;
  int64_t integer(const Json& obj, const std::string& where, const std::string& key, int64_t lo, int64_t hi) const;
  bool boolean(const Json& obj, const std::string& where, const std::string& key) const;
  std::string string(const Json& v, const std::string& where) const;
  const Json& array(const Json& v, const std::string& where, long size) const;
  Eigen::VectorXd vector(const Json& v, const std::string& where, long size) const;
  // A matrix as a list of rows; rows/cols < 0 accept any size (but all rows the same length).
  Eigen::MatrixXd matrix(const Json& v, const std::string& where, long rows, long cols) const;

 private:
  void parse(const std::filesystem::path& path, NonFinite non_finite, const std::string& missing_problem,
             const std::string& missing_fix);
  std::string file_;
  std::string fix_;
  Json root_;
};

}  // namespace amb::model
