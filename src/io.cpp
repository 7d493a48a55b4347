#include "rcgain/io.hpp"

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "rcgain/error.hpp"

namespace rcgain {

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "", "is a directory, not a file");
  // O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused just below); the flag
  // changes nothing for the regular files that are read
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw InputError(path, "", std::string("cannot open file: ") + std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(path, "", std::string("cannot read file: ") + std::strerror(errno));
  // inputs are read whole: a FIFO could block forever and a device (/dev/zero) never ends
  if (!S_ISREG(st.st_mode))
    throw InputError(path, "", "is not a regular file (a FIFO, device or socket): rcgain reads its inputs whole, from regular files only");
  if (static_cast<unsigned long long>(st.st_size) > kMaxInputBytes)
    throw InputError(path, "", "is " + std::to_string(static_cast<long long>(st.st_size)) + " bytes; an rcgain input is at most " +
                                   std::to_string(kMaxInputBytes >> 20) + " MiB");
  std::string text;
  text.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  for (;;) {
    if (got == text.size()) {
      if (text.size() > kMaxInputBytes)  // grown past the cap while being read
        throw InputError(path, "", "grew beyond " + std::to_string(kMaxInputBytes >> 20) + " MiB while being read");
      text.resize(std::min<std::size_t>(kMaxInputBytes + 1, text.size() + 65536));
    }
    const ssize_t k = ::read(fd, text.data() + got, text.size() - got);
    if (k < 0) {
      if (errno == EINTR) continue;
      throw InputError(path, "", std::string("cannot read file: ") + std::strerror(errno));
    }
    if (k == 0) break;
    got += static_cast<std::size_t>(k);
  }
  if (got > kMaxInputBytes)
    throw InputError(path, "", "grew beyond " + std::to_string(kMaxInputBytes >> 20) + " MiB while being read");
  text.resize(got);
  return text;
}

void check_writable(const std::string& path) {
  if (path == "-") return;
  namespace fs = std::filesystem;
  std::error_code ec;
  if (path.empty()) throw InputError(path, "", "an empty output path");
  if (fs::is_directory(path, ec)) throw InputError(path, "", "is a directory, not a file to write");
  const fs::path dir = fs::path(path).has_parent_path() ? fs::path(path).parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) throw InputError(path, "", "its directory " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK | X_OK) != 0) throw InputError(path, "", "its directory " + dir.string() + " is not writable");
}

namespace {

/// Writes `content` to a new temporary file next to `path`; returns its name. InputError (the
/// output is the user's) naming the path and the system's reason on failure.
std::string write_temporary(const std::string& path, const std::string& content) {
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  int fd = ::mkstemp(name.data());
  if (fd < 0) throw InputError(path, "", std::string("cannot create a file here: ") + std::strerror(errno));
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      int e = errno;
      ::close(fd);
      ::unlink(name.data());
      throw InputError(path, "", std::string("cannot write: ") + std::strerror(e));
    }
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  ::fchmod(fd, 0644);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    int e = errno;
    ::unlink(name.data());
    throw InputError(path, "", std::string("cannot write: ") + std::strerror(e));
  }
  return name.data();
}

}  // namespace

void write_file_atomic(const std::string& path, const std::string& content) { write_files_atomic({{path, content}}); }

void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::pair<std::string, std::string>> staged;  // (temporary, final)
  std::string to_stdout;
  auto discard = [&] {
    for (const auto& [tmp, fin] : staged) ::unlink(tmp.c_str());
  };
  try {
    for (const auto& [path, content] : files) {
      if (path == "-") {
        to_stdout += content;
        continue;
      }
      staged.emplace_back(write_temporary(path, content), path);
    }
  } catch (...) {
    discard();
    throw;
  }
  for (std::size_t k = 0; k < staged.size(); ++k)
    if (std::rename(staged[k].first.c_str(), staged[k].second.c_str()) != 0) {
      const int e = errno;
      for (std::size_t j = k; j < staged.size(); ++j) ::unlink(staged[j].first.c_str());
      throw InputError(staged[k].second, "", std::string("cannot replace: ") + std::strerror(e));
    }
  if (!to_stdout.empty()) std::cout << to_stdout << std::flush;
}

}  // namespace rcgain
