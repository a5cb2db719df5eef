#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"

namespace motionpred {
namespace {

std::string errno_text() { return std::strerror(errno); }

std::string folder_of(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
}

// Where writing `path` lands, and how. A symbolic link is followed (the file it points to is
// replaced, the link stays); an existing regular file keeps its permissions; a FIFO or a
// device (/dev/null, /dev/stdout) is written in place, since replacing it by a regular file
// would destroy it.
struct Target {
  std::string path;       // the file to create or replace
  bool exists = false;    // a regular file is already there
  bool in_place = false;  // not a regular file: open and write, no temporary file
  bool append = false;    // in place through a file-descriptor alias: at its end, as `>>`
  mode_t mode = 0;        // of the existing regular file
  dev_t dev = 0;
  ino_t ino = 0;
};

// Whether following `path`'s symbolic links passes through an open file descriptor
// (/dev/stdout -> /proc/self/fd/1, /dev/fd/N): writing there means writing to what the
// caller opened (a pipe, or a file the shell redirected to), never replacing a file.
bool is_descriptor_alias(std::string path) {
  for (int hop = 0; hop < 40; ++hop) {
    if (path.rfind("/proc/", 0) == 0 || path.rfind("/dev/fd/", 0) == 0) return true;
    char link[PATH_MAX];
    const ssize_t n = ::readlink(path.c_str(), link, sizeof link - 1);
    if (n < 0) return false;
    link[n] = '\0';
    path = link[0] == '/' ? std::string(link) : folder_of(path) + "/" + link;
  }
  return false;
}

Target resolve(const std::string& path) {
  Target t;
  t.path = path;
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno != ENOENT && errno != ENOTDIR)
      throw convmotion::Error(path + ": cannot create the output file: " + errno_text());
  } else {
    if (S_ISLNK(st.st_mode)) {
      if (::stat(path.c_str(), &st) != 0)
        throw convmotion::Error(path + ": is a symbolic link to a missing file (" + errno_text() +
                                "): give the file it should point to");
      const bool alias = is_descriptor_alias(path);
      if (alias || !S_ISREG(st.st_mode)) {
        t.in_place = true;  // written through the link itself, as the shell would
        t.append = alias;
        t.dev = st.st_dev;
        t.ino = st.st_ino;
        return t;
      }
      char real[PATH_MAX];
      if (::realpath(path.c_str(), real) == nullptr)
        throw convmotion::Error(path + ": cannot resolve the symbolic link: " + errno_text());
      t.path = real;
    }
    if (S_ISDIR(st.st_mode)) throw convmotion::Error(path + ": is a directory (give a file name)");
    t.exists = S_ISREG(st.st_mode);
    t.in_place = !t.exists;
    t.mode = st.st_mode & 07777;
    t.dev = st.st_dev;
    t.ino = st.st_ino;
    // What a plain open for writing would refuse (a read-only file, for a user other than root).
    if (::access(t.path.c_str(), W_OK) != 0)
      throw convmotion::Error(path + ": cannot write the output file: " + errno_text());
  }
  const std::string folder = folder_of(t.path);
  if (::stat(folder.c_str(), &st) != 0)
    throw convmotion::Error(path + ": cannot create the output file: folder " + folder + ": " + errno_text());
  if (!S_ISDIR(st.st_mode))
    throw convmotion::Error(path + ": cannot create the output file: " + folder + " is not a folder");
  return t;
}

void write_all(int fd, const std::string& content, const std::string& path, const std::string& cleanup) {
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = errno_text();
      ::close(fd);
      if (!cleanup.empty()) ::unlink(cleanup.c_str());
      throw convmotion::Error(path + ": write failed: " + why);
    }
    done += static_cast<size_t>(n);
  }
}

// Creates a hidden temporary file beside t.path holding `content`; returns its name. The
// name does not grow with the output's (a 250-byte file name must still work).
std::string write_temp(const std::string& path, const Target& t, const std::string& content) {
  std::string tmpl = folder_of(t.path) + "/.motionpred-XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw convmotion::Error(path + ": cannot create the output file: " + errno_text());
  const std::string tmp(name.data());
  write_all(fd, content, path, tmp);
  // A replaced file keeps its permissions; a new one is rw-r--r-- less the umask, like a plain open.
  mode_t mode = t.mode;
  if (!t.exists) {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    mode = 0666 & ~mask;
  }
  ::fchmod(fd, mode);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw convmotion::Error(path + ": write failed: " + why);
  }
  return tmp;
}

void write_in_place(const std::string& path, const Target& t, const std::string& content) {
  const int fd = ::open(t.path.c_str(), O_WRONLY | O_CLOEXEC | (t.append ? O_APPEND : 0));
  if (fd < 0) throw convmotion::Error(path + ": cannot write the output file: " + errno_text());
  write_all(fd, content, path, "");
  if (::close(fd) != 0) throw convmotion::Error(path + ": write failed: " + errno_text());
}

}  // namespace

void check_output_location(const std::string& path, const std::vector<std::string>& inputs) {
  if (path == "-") return;
  const Target t = resolve(path);
  if (t.exists)
    for (const std::string& in : inputs) {
      struct stat st {};
      if (::stat(in.c_str(), &st) == 0 && st.st_dev == t.dev && st.st_ino == t.ino)
        throw convmotion::Error(path + ": is the input " + in + ", which the output would overwrite");
    }
}

void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files) {
  // Every target is resolved before anything is written, and every regular file is written
  // to a temporary file before any is renamed into place.
  std::vector<Target> targets;
  for (const auto& [path, content] : files) targets.push_back(path == "-" ? Target{} : resolve(path));
  // FIFOs and devices first, before any temporary file exists: a reader that goes away
  // (EPIPE; motionpred ignores SIGPIPE) or a Ctrl-C while one blocks leaves nothing behind.
  for (size_t i = 0; i < files.size(); ++i)
    if (files[i].first != "-" && targets[i].in_place) write_in_place(files[i].first, targets[i], files[i].second);
  std::vector<std::string> temps(files.size());
  try {
    for (size_t i = 0; i < files.size(); ++i)
      if (files[i].first != "-" && !targets[i].in_place)
        temps[i] = write_temp(files[i].first, targets[i], files[i].second);
  } catch (...) {
    for (const std::string& t : temps)
      if (!t.empty()) ::unlink(t.c_str());
    throw;
  }
  for (size_t i = 0; i < files.size(); ++i) {
    const auto& [path, content] = files[i];
    try {
      if (path == "-") {
        std::cout << content << std::flush;
        if (!std::cout) throw convmotion::Error("stdout: write failed");
      } else if (targets[i].in_place) {
        continue;  // written above
      } else if (std::rename(temps[i].c_str(), targets[i].path.c_str()) != 0) {
        throw convmotion::Error(path + ": cannot write the output file: " + errno_text());
      }
    } catch (...) {
      for (size_t j = i; j < temps.size(); ++j)
        if (!temps[j].empty()) ::unlink(temps[j].c_str());
      throw;
    }
  }
}

void write_file_atomic(const std::string& path, const std::string& content) { write_files_atomic({{path, content}}); }

}  // namespace motionpred
