#include "bench/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace amb::bench {

namespace {

// The path as it can be printed on one line (control characters shown as '?').
std::string printable(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c < 0x20 || c == 0x7f) ? '?' : static_cast<char>(c);
  return out;
}

std::string folder_of(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string name_of(const std::string& path) {
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// Follows symbolic links from `path` to the last one's target. Returns false (and errno) when a
// link cannot be read or there are too many (a loop); `*exists` tells whether the target exists.
bool follow_links(const std::string& path, std::string* target, struct stat* st, bool* exists) {
  std::string p = path;
  for (int hops = 0; hops <= 40; ++hops) {
    if (::lstat(p.c_str(), st) != 0) {
      if (errno != ENOENT) return false;
      *exists = false;
      *target = p;
      return true;
    }
    if (!S_ISLNK(st->st_mode)) {
      *exists = true;
      *target = p;
      return true;
    }
    // Not st_size: the links of /proc (/dev/stdout's) give 64 there whatever their length.
    std::vector<char> buf(4096);
    ssize_t n;
    while ((n = ::readlink(p.c_str(), buf.data(), buf.size())) == static_cast<ssize_t>(buf.size()))
      buf.resize(buf.size() * 2);
    if (n < 0) return false;
    const std::string link(buf.data(), static_cast<size_t>(n));
    p = (!link.empty() && link[0] == '/') ? link : folder_of(p) + "/" + link;
  }
  errno = ELOOP;
  return false;
}

}  // namespace

OutputFile::OutputFile(std::string option, std::string path, bool seekable)
    : option_(std::move(option)), path_(std::move(path)) {
  if (path_.empty()) throw OutputError(option_ + ": the path is empty (give a file name)");
  if (path_.back() == '/') fail("names a folder (give a file name)");
  struct stat st {};
  bool exists = false;
  if (!follow_links(path_, &target_, &st, &exists)) {
    if (errno == ENOTDIR) fail("a file is in the way: a part of the path is not a folder");
    fail("cannot follow the path", errno);
  }
  // What the path opens, as the kernel resolves it. A link whose target is no path name
  // (/dev/stdout -> /proc/self/fd/1 -> "pipe:[1234]") reaches a pipe or terminal only this way:
  // written through by the path given. A regular file must be the one its links name, since the
  // temporary file is renamed over that name (a file with no name, e.g. a deleted file behind
  // /proc/self/fd/N, would otherwise have the link itself replaced).
  struct stat opened {};
  const bool opens = ::stat(path_.c_str(), &opened) == 0;
  if (!exists && opens) {
    if (!S_ISCHR(opened.st_mode) && !S_ISFIFO(opened.st_mode))
      fail("its links lead to a file without a name of its own (such as a deleted file); give a file name");
    exists = true;
    st = opened;
    target_ = path_;
  }
  if (exists && S_ISREG(st.st_mode)) {
    if (opens && (opened.st_dev != st.st_dev || opened.st_ino != st.st_ino))
      fail("its links lead to two different files (give a file name)");
    // This program's own stdout or stderr redirected into the file: replacing the file would cut
    // them off from it.
    for (const int fd : {STDOUT_FILENO, STDERR_FILENO}) {
      struct stat own {};
      if (::fstat(fd, &own) == 0 && own.st_dev == st.st_dev && own.st_ino == st.st_ino)
        fail(std::string("is the file this program's ") + (fd == STDOUT_FILENO ? "stdout" : "stderr") +
             " is redirected to (give the output another file)");
    }
  }
  if (exists) {
    if (S_ISDIR(st.st_mode)) fail("is a folder (give a file name inside it)");
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
      if (seekable)
        fail("is a device or a FIFO, and this output needs a regular file (it is written with seeks)");
      stream_ = true;
      return;
    }
    if (!S_ISREG(st.st_mode)) fail("is not a regular file, a character device or a FIFO (choose another path)");
  }
  const std::string folder = folder_of(target_);
  struct stat fs {};
  if (::stat(folder.c_str(), &fs) != 0) {
    if (errno == ENOENT) fail("its folder " + printable(folder) + " does not exist (create it first)");
    if (errno == ENOTDIR) fail("a file is in the way: a part of " + printable(folder) + " is not a folder");
    fail("cannot reach its folder " + printable(folder), errno);
  }
  if (!S_ISDIR(fs.st_mode)) fail(printable(folder) + " is not a folder");
}

OutputFile::~OutputFile() { discard(); }

void OutputFile::fail(const std::string& what, int err) const {
  std::string m = option_ + " " + printable(path_);
  if (target_ != path_ && !target_.empty()) m += " (-> " + printable(target_) + ")";
  m += ": " + what;
  if (err) m += std::string(" (") + std::strerror(err) + ")";
  throw OutputError(m);
}

std::string OutputFile::reserve() {
  if (!tmp_.empty()) return tmp_;
  std::string tmpl = folder_of(target_) + "/." + name_of(target_) + ".tmp.XXXXXX";
  if (stream_) {
    const char* dir = std::getenv("TMPDIR");
    tmpl = std::string(dir && *dir ? dir : "/tmp") + "/amb-hil-spool.XXXXXX";
    spool_ = true;
  }
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) fail("cannot create a file in its folder (check that it is writable)", errno);
  tmp_ = buf.data();
  // The mode a plain create would give (or the replaced file's), not mkstemp's 0600.
  struct stat st {};
  mode_t mode;
  if (spool_) {
    mode = 0600;
  } else if (::stat(target_.c_str(), &st) == 0 && S_ISREG(st.st_mode)) {
    mode = st.st_mode & 07777;
  } else {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    mode = 0666 & ~mask;
  }
  if (::fchmod(fd, mode) != 0) {
    const int e = errno;
    ::close(fd);
    discard();
    fail("cannot set the file's mode", e);
  }
  if (::close(fd) != 0) {
    const int e = errno;
    discard();
    fail("cannot create the file", e);
  }
  return tmp_;
}

std::FILE* OutputFile::open() {
  if (file_) return file_;
  int fd;
  if (stream_ && !spool_) {
    fd = ::open(target_.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);  // never created, truncated or replaced
    if (fd < 0) fail("cannot open the device or FIFO for writing", errno);
  } else {
    const std::string name = reserve();
    fd = ::open(name.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
    if (fd < 0) {
      const int e = errno;
      discard();
      fail("cannot open the temporary file beside it", e);
    }
  }
  file_ = ::fdopen(fd, "w");
  if (!file_) {
    const int e = errno;
    ::close(fd);
    discard();
    fail("cannot open the file", e);
  }
  return file_;
}

void OutputFile::write(const std::string& text) {
  if (!file_) open();
  if (!text.empty() && std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    const int e = errno;
    discard();
    fail("writing failed (free some space, or choose another file)", e);
  }
}

void OutputFile::check() const {
  if (file_ && std::ferror(file_)) fail("writing failed (free some space, or choose another file)", errno);
}

uint64_t OutputFile::reserved_size() const {
  struct stat st {};
  if (tmp_.empty() || ::stat(tmp_.c_str(), &st) != 0) fail("the file being written is gone", errno);
  return static_cast<uint64_t>(st.st_size);
}

void OutputFile::commit() {
  if (committed_) return;
  if (spool_) {  // the spool's bytes through to the device or FIFO, every write checked
    const int in = ::open(tmp_.c_str(), O_RDONLY | O_CLOEXEC);
    if (in < 0) fail("cannot read back the spool file", errno);
    const int out = ::open(target_.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (out < 0) {
      const int e = errno;
      ::close(in);
      discard();
      fail("cannot open the device or FIFO for writing", e);
    }
    std::vector<char> buf(1 << 16);
    int e = 0;
    for (;;) {
      const ssize_t n = ::read(in, buf.data(), buf.size());
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) { e = errno; break; }
      if (n == 0) break;
      for (ssize_t done = 0; done < n;) {
        const ssize_t w = ::write(out, buf.data() + done, static_cast<size_t>(n - done));
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) { e = w < 0 ? errno : EIO; break; }
        done += w;
      }
      if (e) break;
    }
    ::close(in);
    if (::close(out) != 0 && !e) e = errno;
    discard();
    if (e) fail("writing failed (free some space, or choose another file)", e);
    committed_ = true;
    return;
  }
  if (file_) {
    int e = 0;
    if (std::ferror(file_) || std::fflush(file_) != 0) e = errno ? errno : EIO;
    // A regular file's data on disk before it replaces the old one (a pipe or device cannot sync).
    if (!e && !stream_ && ::fsync(fileno(file_)) != 0 && errno != EINVAL && errno != EROFS) e = errno;
    std::FILE* f = file_;
    file_ = nullptr;
    if (std::fclose(f) != 0 && !e) e = errno ? errno : EIO;
    if (e) {
      discard();
      fail("writing failed (free some space, or choose another file)", e);
    }
  }
  if (!stream_) {
    if (tmp_.empty()) reserve();  // nothing was written: an empty file
    // Still a regular file or no file at all: never renamed over anything else that took its place.
    struct stat now {};
    if (::lstat(target_.c_str(), &now) == 0 && !S_ISREG(now.st_mode)) {
      discard();
      fail("is no longer a regular file (it was replaced during the run; left as it is)");
    }
    if (std::rename(tmp_.c_str(), target_.c_str()) != 0) {
      const int e = errno;
      discard();
      fail("cannot put the file in place", e);
    }
    tmp_.clear();
  }
  committed_ = true;
}

void OutputFile::discard() noexcept {
  if (file_) {
    std::fclose(file_);
    file_ = nullptr;
  }
  if (!tmp_.empty()) {
    ::unlink(tmp_.c_str());
    tmp_.clear();
  }
}

void OutputFile::write_whole(const std::string& option, const std::string& path, const std::string& text) {
  OutputFile out(option, path);
  out.open();
  out.write(text);
  out.commit();
}

std::string OutputFile::resolved(const std::string& path) {
  std::string target;
  struct stat st {};
  bool exists = false;
  if (path.empty() || !follow_links(path, &target, &st, &exists)) return path;
  // The folder in its canonical form, so that a/./b and a/b compare equal.
  char* real = ::realpath(folder_of(target).c_str(), nullptr);
  if (!real) return target;
  std::string out = std::string(real) + "/" + name_of(target);
  std::free(real);
  return out;
}

}  // namespace amb::bench
