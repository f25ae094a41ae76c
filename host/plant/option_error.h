#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace amb::plant {

// A bad PlantOptions field: std::invalid_argument "PlantOptions.<field>: <problem>" (the one form
// every check of the plant's options throws; the bench prints it as one line).
[[noreturn]] inline void bad_option(const std::string& field, const std::string& problem) {
  throw std::invalid_argument("PlantOptions." + field + ": " + problem);
}

// A number as the messages print it (the stream's default format).
inline std::string option_value(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

}  // namespace amb::plant
