#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>

#include "cli.hpp"
#include "convmotion/convmotion.hpp"

namespace motionpred {
namespace {

std::string errno_text() { return std::strerror(errno); }

// Creates `path`.tmp-XXXXXX beside `path` holding `content`; returns its name.
std::string write_temp(const std::string& path, const std::string& content) {
  std::string tmpl = path + ".tmp-XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw convmotion::Error(path + ": cannot create the output file: " + errno_text());
  const std::string tmp(name.data());
  size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string why = errno_text();
      ::close(fd);
      ::unlink(tmp.c_str());
      throw convmotion::Error(path + ": write failed: " + why);
    }
    done += static_cast<size_t>(n);
  }
  // Output files are meant to be read by others: rw-r--r-- less the umask, like a plain open.
  const mode_t mask = ::umask(0);
  ::umask(mask);
  ::fchmod(fd, 0666 & ~mask);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw convmotion::Error(path + ": write failed: " + why);
  }
  return tmp;
}

}  // namespace

void check_output_location(const std::string& path) {
  if (path == "-") return;
  const size_t slash = path.find_last_of('/');
  const std::string folder = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  struct stat st {};
  if (::stat(folder.c_str(), &st) != 0)
    throw convmotion::Error(path + ": cannot create the output file: folder " + folder + ": " + errno_text());
  if (!S_ISDIR(st.st_mode))
    throw convmotion::Error(path + ": cannot create the output file: " + folder + " is not a folder");
}

void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> temps;
  try {
    for (const auto& [path, content] : files) {
      if (path == "-") continue;
      temps.push_back(write_temp(path, content));
    }
  } catch (...) {
    for (const std::string& t : temps) ::unlink(t.c_str());
    throw;
  }
  size_t i = 0;
  for (const auto& [path, content] : files) {
    if (path == "-") {
      std::cout << content << std::flush;
      if (!std::cout) throw convmotion::Error("stdout: write failed");
      continue;
    }
    if (std::rename(temps[i].c_str(), path.c_str()) != 0) {
      const std::string why = errno_text();
      for (size_t j = i; j < temps.size(); ++j) ::unlink(temps[j].c_str());
      throw convmotion::Error(path + ": cannot write the output file: " + why);
    }
    ++i;
  }
}

void write_file_atomic(const std::string& path, const std::string& content) { write_files_atomic({{path, content}}); }

}  // namespace motionpred
