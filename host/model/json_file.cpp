#include "model/json_file.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace amb::model {

std::string quote_non_finite(const std::string& text) {
  std::string out;
  out.reserve(text.size() + 64);
  bool in_string = false;
  for (size_t n = 0; n < text.size(); ++n) {
    const char c = text[n];
    if (in_string) {
      out += c;
      if (c == '\\' && n + 1 < text.size()) {
        out += text[++n];
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
      continue;
    }
    bool replaced = false;
    if (c != 'N' && c != 'I' && c != '-') {
      out += c;
      continue;
    }
    for (const char* token : {"NaN", "-Infinity", "Infinity"}) {
      const size_t len = std::char_traits<char>::length(token);
      if (text.compare(n, len, token) == 0) {
        out += '"';
        out += token;
        out += '"';
        n += len - 1;
        replaced = true;
        break;
      }
    }
    if (!replaced) out += c;
  }
  return out;
}

JsonFile::JsonFile(const std::filesystem::path& path, std::string fix, NonFinite non_finite)
    : file_(path.string()), fix_(std::move(fix)) {
  parse(path, non_finite, "cannot be read (file missing?)", fix_);
}

JsonFile::JsonFile(const std::filesystem::path& path, std::string fix, NonFinite non_finite,
                   const std::string& missing_problem, const std::string& missing_fix)
    : file_(path.string()), fix_(std::move(fix)) {
  parse(path, non_finite, missing_problem, missing_fix);
}

void JsonFile::parse(const std::filesystem::path& path, NonFinite non_finite, const std::string& missing_problem,
                     const std::string& missing_fix) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("<file>", missing_problem, missing_fix);
  std::stringstream buffer;
  buffer << in.rdbuf();
  try {
    root_ = Json::parse(non_finite == NonFinite::kQuote ? quote_non_finite(buffer.str()) : buffer.str());
  } catch (const Json::exception& err) {  // parse_error, and out_of_range for a number like 1e999
    fail("<syntax>", std::string("not valid JSON: ") + err.what());
  }
  if (!root_.is_object()) fail("<root>", "must be a JSON object");
}

void JsonFile::fail(const std::string& key, const std::string& problem) const { fail(key, problem, fix_); }

void JsonFile::fail(const std::string& key, const std::string& problem, const std::string& fix) const {
  throw ModelError(file_, key, problem, fix);
}

std::string JsonFile::format(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

const Json& JsonFile::child(const Json& obj, const std::string& where, const std::string& key) const {
  if (!obj.is_object()) fail(where, "must be an object");
  const auto it = obj.find(key);
  if (it == obj.end()) fail(join(where, key), "missing key");
  return *it;
}

double JsonFile::number(const Json& v, const std::string& where) const {
  if (v.is_string()) {
    const auto s = v.get<std::string>();
    if (s == "NaN") fail(where, "is NaN (not a finite number)");
    if (s == "Infinity" || s == "-Infinity") fail(where, "is " + s + " (not a finite number)");
  }
  if (!v.is_number()) fail(where, std::string("must be a number, got ") + v.type_name());
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(where, "is not a finite number");
  return x;
}

double JsonFile::positive(const Json& obj, const std::string& where, const std::string& key) const {
  const double x = number(obj, where, key);
  if (!(x > 0.0)) fail(join(where, key), "must be positive, got " + format(x));
  return x;
}

double JsonFile::nonnegative(const Json& obj, const std::string& where, const std::string& key) const {
  const double x = number(obj, where, key);
  if (x < 0.0) fail(join(where, key), "must not be negative, got " + format(x));
  return x;
}

int64_t JsonFile::integer(const Json& obj, const std::string& where, const std::string& key, int64_t lo,
                          int64_t hi) const {
  const Json& v = child(obj, where, key);
  const std::string at = join(where, key);
  if (!v.is_number_integer()) fail(at, std::string("must be an integer, got ") + v.type_name());
  const int64_t n = v.get<int64_t>();
  if (n < lo || n > hi)
    fail(at, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(n));
  return n;
}

bool JsonFile::boolean(const Json& obj, const std::string& where, const std::string& key) const {
  const Json& v = child(obj, where, key);
  if (!v.is_boolean()) fail(join(where, key), std::string("must be true or false, got ") + v.type_name());
  return v.get<bool>();
}

std::string JsonFile::string(const Json& v, const std::string& where) const {
  if (!v.is_string()) fail(where, std::string("must be a string, got ") + v.type_name());
  return v.get<std::string>();
}

const Json& JsonFile::array(const Json& v, const std::string& where, long size) const {
  if (!v.is_array()) fail(where, std::string("must be an array, got ") + v.type_name());
  if (size >= 0 && static_cast<long>(v.size()) != size)
    fail(where, "has " + std::to_string(v.size()) + " entries, expected " + std::to_string(size));
  return v;
}

Eigen::VectorXd JsonFile::vector(const Json& v, const std::string& where, long size) const {
  array(v, where, size);
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  for (size_t n = 0; n < v.size(); ++n)
    out(static_cast<Eigen::Index>(n)) = number(v[n], where + "[" + std::to_string(n) + "]");
  return out;
}

Eigen::MatrixXd JsonFile::matrix(const Json& v, const std::string& where, long rows, long cols) const {
  array(v, where, rows);
  if (v.empty()) fail(where, "must not be empty");
  const Json& first = v[0];
  if (!first.is_array()) fail(where + "[0]", std::string("must be a row (array), got ") + first.type_name());
  const long width = cols >= 0 ? cols : static_cast<long>(first.size());
  // every row's length before the allocation: sizes from a damaged file could ask for 80 GB
  for (size_t r = 0; r < v.size(); ++r) array(v[r], where + "[" + std::to_string(r) + "]", width);
  Eigen::MatrixXd out(static_cast<Eigen::Index>(v.size()), width);
  for (size_t r = 0; r < v.size(); ++r) {
    const std::string row_at = where + "[" + std::to_string(r) + "]";
    for (long c = 0; c < width; ++c)
      out(static_cast<Eigen::Index>(r), c) =
          number(v[r][static_cast<size_t>(c)], row_at + "[" + std::to_string(c) + "]");
  }
  return out;
}

}  // namespace amb::model
