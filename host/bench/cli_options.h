// hil_bench's options, declared once: each with its type, range or choices and meaning. The
// declaration adds the CLI11 option (with a check that parses the value strictly: an integer as a
// decimal integer in its range, never wrapped or clamped and never a float; a number finite and in
// its range; a path or name never empty), shows the type and range in --help, and is dumped by
// --help-json for tools (tests/fuzz/cli_fuzz.py generates command lines from it).
// Only main.cpp includes this (it needs CLI11).
#pragma once

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace amb::bench::cli {

using ojson = nlohmann::ordered_json;

// The whole message for the last value a check refused ("--seed -1: ..."); CLI11 would prefix
// its own "--seed: ", so main prints this one instead.
inline std::string& refused() {
  static std::string message;
  return message;
}

inline std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  if (out.size() > 80) out = out.substr(0, 77) + "...";
  return out;
}

// CLI11's own messages on one line.
inline std::string printable_lines(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c < 0x20 || c == 0x7f) ? ' ' : static_cast<char>(c);
  return out;
}

inline std::string shown(const std::string& s) { return s.empty() ? "''" : printable(s); }

// Strict decimal integer: [+-]digits, nothing else. False for anything else (and for a number
// past 38 digits, which no option takes).
inline bool parse_integer(const std::string& s, __int128* value) {
  size_t i = 0;
  bool negative = false;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) negative = s[i++] == '-';
  if (i == s.size() || s.size() - i > 38) return false;
  __int128 v = 0;
  for (; i < s.size(); ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    v = v * 10 + (s[i] - '0');
  }
  *value = negative ? -v : v;
  return true;
}

inline std::string to_string(__int128 v) {
  if (v == 0) return "0";
  const bool negative = v < 0;
  unsigned __int128 u = negative ? static_cast<unsigned __int128>(-(v + 1)) + 1 : static_cast<unsigned __int128>(v);
  std::string digits;
  while (u) {
    digits.insert(digits.begin(), static_cast<char>('0' + static_cast<int>(u % 10)));
    u /= 10;
  }
  return negative ? "-" + digits : digits;
}

// The shortest text that reads back to the same double ("60", "0.2", "1e-300").
inline std::string number_text(double v) {
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

class Declarations {
 public:
  explicit Declarations(CLI::App& app) : app_(app) {}

  // An integer option in [lo, hi] (both inclusive); `choices` non-empty: one of them.
  template <class T>
  CLI::Option* integer(const std::string& name, T& var, __int128 lo, __int128 hi, const std::string& help,
                       ojson extra = ojson::object(), std::vector<long long> choices = {}) {
    const std::string range = choices.empty() ? "[" + to_string(lo) + ", " + to_string(hi) + "]" : choice_text(choices);
    CLI::Option* o = app_.add_option(name, var, help);
    o->type_name(choices.empty() ? "INT in " + range : "INT in " + range);
    o->transform(CLI::Validator(
        [name, lo, hi, choices, range](std::string& s) -> std::string {
          __int128 v = 0;
          const bool whole = parse_integer(s, &v);
          bool ok = whole && v >= lo && v <= hi;
          if (ok && !choices.empty()) {
            ok = false;
            for (long long c : choices) ok = ok || v == c;
          }
          if (!ok) {
            // Digits past what parse_integer reads are a number too: out of range, not "not an integer".
            const bool digits = !whole && s.size() > 38 && s.find_first_not_of("0123456789", s[0] == '-' || s[0] == '+') ==
                                                              std::string::npos;
            refused() = name + " " + shown(s) + ": " +
                        (whole || digits ? std::string("out of range: must be ") + (choices.empty() ? "in " : "one of ") + range
                               : "not an integer (give a whole number " + std::string(choices.empty() ? "in " : "of ") +
                                     range + ")");
            return refused();
          }
          s = to_string(v);  // the decimal form: CLI11's own conversion (base 0) then reads the same number
          return std::string();
        },
        "", "integer"));
    ojson d = base(name, "integer", help);
    if (choices.empty()) {
      d["min"] = ojson::parse(to_string(lo));
      d["max"] = ojson::parse(to_string(hi));
    } else {
      d["choices"] = choices;
    }
    merge(d, extra);
    decl_.push_back(d);
    return o;
  }

  // A finite number in its range (lo_open / hi_open: the bound itself excluded).
  CLI::Option* number(const std::string& name, double& var, double lo, double hi, bool lo_open, bool hi_open,
                      const std::string& unit, const std::string& help, ojson extra = ojson::object()) {
    const std::string range = std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) +
                              (hi_open ? ")" : "]") + (unit.empty() ? "" : " " + unit);
    CLI::Option* o = app_.add_option(name, var, help);
    o->type_name("NUMBER in " + range);
    o->transform(CLI::Validator(
        [name, lo, hi, lo_open, hi_open, range](std::string& s) -> std::string {
          errno = 0;
          char* end = nullptr;
          const double v = s.empty() || std::isspace(static_cast<unsigned char>(s[0])) ? NAN : std::strtod(s.c_str(), &end);
          // A plain decimal number only: no hex float (0x1p3), no "nan" or "inf".
          const bool plain = s.find_first_not_of("0123456789+-.eE") == std::string::npos;
          const bool parsed = !s.empty() && end == s.c_str() + s.size() && (plain || !std::isfinite(v));
          if (!parsed || !std::isfinite(v)) {
            refused() = name + " " + shown(s) + ": " +
                        (parsed ? "not a finite number" : "not a number") + " (give a number in " + range + ")";
            return refused();
          }
          if ((lo_open ? !(v > lo) : !(v >= lo)) || (hi_open ? !(v < hi) : !(v <= hi))) {
            refused() = name + " " + shown(s) + ": out of range: must be in " + range;
            return refused();
          }
          s = number_text(v);
          return std::string();
        },
        "", "number"));
    ojson d = base(name, "number", help);
    d["min"] = lo;
    d["max"] = hi;
    d["min_open"] = lo_open;
    d["max_open"] = hi_open;
    if (!unit.empty()) d["unit"] = unit;
    merge(d, extra);
    decl_.push_back(d);
    return o;
  }

  // A name or value that must not be empty; `choices` non-empty: one of them. `type` for the
  // declaration: "string", "choice", "path_out" (a file the bench writes), "path_in" (a file or
  // folder it reads), "url".
  CLI::Option* text(const std::string& name, std::string& var, const std::string& type, const std::string& help,
                    std::vector<std::string> choices = {}, ojson extra = ojson::object()) {
    CLI::Option* o = app_.add_option(name, var, help);
    std::string list;
    for (const std::string& c : choices) list += (list.empty() ? "" : "|") + c;
    if (!choices.empty()) o->type_name(list);
    else if (type == "path_out") o->type_name("FILE");
    else if (type == "path_in") o->type_name("PATH");
    else if (type == "url") o->type_name("URL");
    const std::string what = type == "path_out" ? "a file name" : type == "path_in" ? "a path" : "a value";
    o->check(CLI::Validator(
        [name, choices, list, what](std::string& s) -> std::string {
          if (s.empty()) {
            refused() = name + ": the value is empty (give " + (choices.empty() ? what : "one of " + list) + ")";
            return refused();
          }
          if (!choices.empty()) {
            bool ok = false;
            for (const std::string& c : choices) ok = ok || s == c;
            if (!ok) {
              refused() = name + " " + shown(s) + ": not one of " + list;
              return refused();
            }
          }
          return std::string();
        },
        "", "text"));
    ojson d = base(name, choices.empty() ? type : "choice", help);
    if (!choices.empty()) d["choices"] = choices;
    merge(d, extra);
    decl_.push_back(d);
    return o;
  }

  // `names`: "--a" or "--a,!--no-a" (a flag and its negation).
  CLI::Option* flag(const std::string& names, bool& var, const std::string& help, ojson extra = ojson::object()) {
    CLI::Option* o = app_.add_flag(names, var, help);
    const size_t comma = names.find(",!");
    ojson d = base(names.substr(0, comma), "flag", help);
    if (comma != std::string::npos) d["negation"] = names.substr(comma + 2);
    merge(d, extra);
    decl_.push_back(d);
    return o;
  }

  // An option added by hand (its own CLI11 checks): only its declaration.
  void note(const ojson& d) { decl_.push_back(d); }

  // Records the default shown by --help in the declaration too.
  void set_default(const std::string& name, const ojson& value) {
    for (ojson& d : decl_)
      if (d["name"] == name) d["default"] = value;
  }

  ojson dump(const std::string& tool, const std::string& description) const {
    ojson j;
    j["tool"] = tool;
    j["description"] = description;
    j["options"] = decl_;
    j["exit_codes"] = {{"0", "the job ran"}, {"1", "the run failed"}, {"2", "bad input (one line on stderr)"},
                       {"130", "interrupted"}};
    return j;
  }

 private:
  static std::string choice_text(const std::vector<long long>& choices) {
    std::string t = "{";
    for (size_t i = 0; i < choices.size(); ++i) t += (i ? ", " : "") + std::to_string(choices[i]);
    return t + "}";
  }
  static ojson base(const std::string& name, const std::string& type, const std::string& help) {
    ojson d;
    d["name"] = name;
    d["type"] = type;
    d["help"] = help;
    return d;
  }
  static void merge(ojson& d, const ojson& extra) {
    for (auto it = extra.begin(); it != extra.end(); ++it) d[it.key()] = it.value();
  }
  CLI::App& app_;
  ojson decl_ = ojson::array();
};

}  // namespace amb::bench::cli
