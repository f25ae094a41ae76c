// Shared part of the libFuzzer targets of the C++ loaders of model artefacts.
//
// Each target replaces one file of a scratch copy of the model folder (AMB_MODEL_DIR: the files
// the loader reads together, copied once) with the fuzzer's input and runs the loader. The
// property: the loader either accepts the file or throws its own error type (a one-line message
// that starts with the file's path); any other exception aborts (libFuzzer reports a crash), and
// so do AddressSanitizer and UndefinedBehaviorSanitizer findings, hangs (-timeout) and
// allocations beyond -rss_limit_mb / -malloc_limit_mb.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <typeinfo>

namespace amb::fuzz {

namespace fs = std::filesystem;

struct ScratchDir {
  fs::path path;
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// The scratch model folder: `files` (paths relative to the model folder) copied from AMB_MODEL_DIR
// on the first call; removed at exit.
inline const fs::path& scratch(std::initializer_list<const char*> files = {}) {
  static const ScratchDir dir = [&] {
    const char* model = std::getenv("AMB_MODEL_DIR");
    if (!model || !*model) {
      std::fprintf(stderr, "fuzz: set AMB_MODEL_DIR to the generated model folder (build/model)\n");
      std::abort();
    }
    const fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    const fs::path d = base / ("amb_libfuzzer_" + std::to_string(::getpid()));
    for (const char* f : files) {
      fs::create_directories((d / f).parent_path());
      fs::copy_file(fs::path(model) / f, d / f, fs::copy_options::overwrite_existing);
    }
    return ScratchDir{d};   // guaranteed elision: no temporary removes the folder
  }();
  return dir.path;
}

inline void write_file(const fs::path& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

// Runs `load`; returns normally if it accepted the file or threw `Error` with a one-line message
// naming `path`; aborts otherwise.
template <class Error, class Load>
void expect_accept_or_refuse(const fs::path& path, Load&& load) {
  try {
    load();
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.find('\n') != std::string::npos || what.rfind(path.string(), 0) != 0) {
      std::fprintf(stderr, "fuzz: the loader's error is not one line starting with %s: %s\n", path.c_str(), e.what());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: %s: another exception than the loader's error: %s: %s\n", path.c_str(),
                 typeid(e).name(), e.what());
    std::abort();
  }
}

}  // namespace amb::fuzz
