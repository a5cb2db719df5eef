// Where the installed data is: found at run time, so that an install moved to another prefix
// (or a copy of bin/ and lib/ beside share/) finds its own files.
#include <dlfcn.h>
#include <sys/stat.h>

#include <cstdlib>
#include <string>

#include "convmotion/convmotion.hpp"

#ifndef CONVMOTION_INSTALL_DATADIR
#define CONVMOTION_INSTALL_DATADIR ""
#endif

namespace convmotion {
namespace {

bool is_directory(const std::string& path) {
  struct stat st {};
  return !path.empty() && ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

// An object of this library's: dladdr finds the file that holds it.
const char kAnchor = 0;

// The folder of the library (or the program, for the static library) that holds this code.
std::string module_dir() {
  Dl_info info{};
  if (::dladdr(&kAnchor, &info) == 0 || info.dli_fname == nullptr) return {};
  std::string path = info.dli_fname;
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

}  // namespace

std::string data_dir() {
  std::string tried;
  const char* env = std::getenv("CONVMOTION_DATA_DIR");
  if (env != nullptr && *env != '\0') {
    if (is_directory(env)) return env;
    throw Error(std::string("data_dir: $CONVMOTION_DATA_DIR is \"") + env + "\", which is not a directory");
  }
  const std::string dir = module_dir();
  if (!dir.empty()) {
    const std::string beside = dir + "/../share/convmotion";
    if (is_directory(beside)) return beside;
    tried += beside;
  }
  const std::string configured = CONVMOTION_INSTALL_DATADIR;
  if (is_directory(configured)) return configured;
  if (!configured.empty()) tried += (tried.empty() ? "" : ", ") + configured;
  throw Error("data_dir: no convmotion data folder (tried " + (tried.empty() ? std::string("nothing") : tried) +
              "; set CONVMOTION_DATA_DIR or install with cmake --install)");
}

}  // namespace convmotion
