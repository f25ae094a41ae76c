// libFuzzer target: the interpolators' table images (build/model/interp/bilinear/rows_even.memh
// through amb::golden::BilinearModel::load, interp/quadratic/geometry.memh through
// QuadraticModel::load); the first input byte chooses which.
#include <stdexcept>

#include "fuzz_common.h"
#include "golden/interp_model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto& dir = amb::fuzz::scratch({"interp/bilinear/geometry.memh", "interp/bilinear/rows_even.memh",
                                        "interp/bilinear/rows_odd.memh", "interp/quadratic/geometry.memh",
                                        "interp/quadratic/c0.memh", "interp/quadratic/c1.memh", "interp/quadratic/c2.memh",
                                        "interp/quadratic/c3.memh", "interp/quadratic/c4.memh"});
  if (size == 0) return 0;
  const bool quadratic = data[0] & 1;
  const auto path = dir / (quadratic ? "interp/quadratic/geometry.memh" : "interp/bilinear/rows_even.memh");
  const auto original = path.string() + ".orig";
  if (!amb::fuzz::fs::exists(original)) amb::fuzz::fs::copy_file(path, original);
  amb::fuzz::write_file(path, data + 1, size - 1);
  amb::fuzz::expect_accept_or_refuse<std::runtime_error>(path, [&] {
    if (quadratic)
      amb::golden::QuadraticModel::load(path.parent_path().string());
    else
      amb::golden::BilinearModel::load(path.parent_path().string());
  });
  amb::fuzz::fs::copy_file(original, path, amb::fuzz::fs::copy_options::overwrite_existing);
  return 0;
}
