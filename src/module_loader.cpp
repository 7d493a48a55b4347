// Finding and loading rcgain's run-time modules (module_loader.hpp).
#include "module_loader.hpp"

#include <cstdlib>
#include <stdexcept>
#include <system_error>

#include <dlfcn.h>

#ifndef RCGAIN_MODULE_BUILD_DIR
#error "RCGAIN_MODULE_BUILD_DIR, RCGAIN_MODULE_INSTALL_DIR and RCGAIN_MODULE_DIR_FROM_BINDIR come from CMakeLists.txt"
#endif

namespace rcgain::detail {

namespace fs = std::filesystem;

std::vector<fs::path> module_candidates(const std::string& file, const void* anchor) {
  std::vector<fs::path> dirs;
  auto add = [&](const fs::path& d) {
    if (d.empty()) return;
    for (const fs::path& e : dirs)
      if (e == d) return;
    dirs.push_back(d);
  };
  if (const char* env = std::getenv("RCGAIN_MODULE_DIR"); env && *env) add(env);
  std::vector<fs::path> homes;  // directories of the binary holding `anchor` and of the executable
  Dl_info info{};
  if (anchor && ::dladdr(anchor, &info) && info.dli_fname && *info.dli_fname) {
    std::error_code ec;
    const fs::path p = fs::absolute(info.dli_fname, ec);
    if (!ec) homes.push_back(p.parent_path());
  }
  {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) homes.push_back(exe.parent_path());
  }
  for (const fs::path& h : homes) add(h);
  for (const fs::path& h : homes) add((h / RCGAIN_MODULE_DIR_FROM_BINDIR).lexically_normal());
  add(RCGAIN_MODULE_BUILD_DIR);
  add(RCGAIN_MODULE_INSTALL_DIR);
  std::vector<fs::path> out;
  out.reserve(dirs.size());
  for (const fs::path& d : dirs) out.push_back(d / file);
  return out;
}

void* load_module_symbol(const std::vector<fs::path>& candidates, const char* symbol, const std::string& what,
                         const std::function<std::string(void*)>& check) {
  std::string tried;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (!fs::exists(c, ec)) {
      tried += "\n  " + c.string() + ": not there";
      continue;
    }
    void* h = ::dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = ::dlerror();
      tried += "\n  " + c.string() + ": " + (e ? e : "dlopen failed");
      continue;
    }
    void* fn = ::dlsym(h, symbol);
    if (!fn) {
      tried += "\n  " + c.string() + ": no symbol " + symbol;
      ::dlclose(h);
      continue;
    }
    if (check) {
      const std::string why = check(h);
      if (!why.empty()) {
        tried += "\n  " + c.string() + ": " + why;
        ::dlclose(h);
        continue;
      }
    }
    return fn;  // kept loaded for the rest of the process
  }
  throw std::runtime_error("cannot load " + what + " (rebuild or reinstall rcgain, or set RCGAIN_MODULE_DIR to the directory that holds it); tried:" + tried);
}

std::function<std::string(void* handle)> abi_check(const char* abi_symbol, std::string ours) {
  return [abi_symbol, ours = std::move(ours)](void* handle) -> std::string {
    auto abi = reinterpret_cast<const char* (*)()>(::dlsym(handle, abi_symbol));
    if (!abi) return std::string("no symbol ") + abi_symbol;
    const std::string theirs = abi();
    return theirs == ours ? std::string() : "built for " + theirs + ", not " + ours;
  };
}

}  // namespace rcgain::detail
