// An output file of hil_bench (--report, --csv, --trace, --lcm-log): written whole or not at all,
// and nothing that is not a regular file is ever replaced (docs/guarantees.md, outputs).
//
//   - a symbolic link is followed (to its last target, which may not exist yet): the link stays,
//     and the output goes to the target;
//   - a regular file, or a name that does not exist yet: written to a temporary file beside it
//     (same folder, so the rename cannot cross file systems), which commit() renames over it; a
//     failed write leaves the old file as it was, and the temporary file is removed;
//   - a character device or a FIFO: written through as a stream (opened for writing, never
//     created, truncated or renamed); `seekable` outputs (the FST trace) refuse it;
//   - a folder, a socket or a block device: refused.
// Every write, flush and close is checked; every problem is an OutputError of one line naming the
// option, the path, the problem and the fix.
#pragma once

#include <cstdio>
#include <stdexcept>
#include <string>

namespace amb::bench {

// Thrown by the bench for a file it cannot write (one line: the path, the problem, the fix).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class OutputFile {
 public:
  // Resolves `path` for `option` (e.g. "--csv"). Throws OutputError for an empty path, a folder,
  // a missing folder, a link loop, a socket or block device, or (seekable) a stream.
  OutputFile(std::string option, std::string path, bool seekable = false);
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile();  // an output not committed: its temporary file is removed

  // The path given and the file the output lands in (the link's target for a link).
  const std::string& path() const { return path_; }
  const std::string& target() const { return target_; }
  bool stream() const { return stream_; }

  // Opens the output for writing and returns the file (owned here; buffered). For a regular
  // target this creates the temporary file. Throws OutputError.
  std::FILE* open();
  // For a writer that opens the file by name itself (the FST trace, the LCM log): creates the
  // temporary file and returns its name. For a regular target it lies beside the target; for a
  // device or FIFO it is a spool file in $TMPDIR (or /tmp) whose bytes commit() writes through to
  // the target, every write checked. Throws OutputError.
  std::string reserve();
  // The size of the reserved file now (after its writer closed it). Throws OutputError.
  uint64_t reserved_size() const;
  // Writes `text` (after open()); throws OutputError when the write fails.
  void write(const std::string& text);
  // Throws OutputError if a write through the FILE* of open() has failed so far.
  void check() const;
  // Flushes, syncs and closes the file, then renames the temporary file over the target. Throws
  // OutputError (the temporary file removed, the target untouched) when any of it fails.
  void commit();
  // Removes the temporary file (if any) and closes the file; never throws.
  void discard() noexcept;

  // The whole of `text` into `path` (open, write, commit). Throws OutputError.
  static void write_whole(const std::string& option, const std::string& path, const std::string& text);
  // The file an output path lands in (links followed), for telling two outputs apart; `path` as
  // given when it cannot be resolved (OutputFile reports that problem).
  static std::string resolved(const std::string& path);

 private:
  [[noreturn]] void fail(const std::string& what, int err = 0) const;
  std::string option_, path_, target_, tmp_;
  bool spool_ = false;  // tmp_ is a spool file of a stream target
  bool stream_ = false;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

}  // namespace amb::bench
