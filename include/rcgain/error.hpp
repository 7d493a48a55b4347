// The one error type for bad input: which file, which field (RFC 6901 JSON pointer), and why.
// The command-line front end maps it to exit code 2.
#pragma once

#include <stdexcept>
#include <string>

namespace rcgain {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string pointer, std::string reason)
      : std::runtime_error(format(file, pointer, reason)),
        file_(std::move(file)),
        pointer_(std::move(pointer)),
        reason_(std::move(reason)) {}

  const std::string& file() const { return file_; }
  /// JSON pointer of the offending field ("" for the whole document, or an XML element path).
  const std::string& pointer() const { return pointer_; }
  const std::string& reason() const { return reason_; }

 private:
  /// "file: pointer: reason" (an empty part left out), at most kMaxMessage bytes: a message
  /// never echoes a megabyte of input back (cut at a UTF-8 character boundary).
  static std::string format(const std::string& file, const std::string& pointer, const std::string& reason) {
    // a file name may hold any byte but '/' and NUL: its control characters (a newline would split
    // the message over two lines) are written as \xNN
    std::string s;
    for (char c : file) {
      if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
        static const char* hex = "0123456789abcdef";
        s += "\\x";
        s += hex[(static_cast<unsigned char>(c) >> 4) & 0xf];
        s += hex[static_cast<unsigned char>(c) & 0xf];
      } else {
        s += c;
      }
    }
    if (!pointer.empty()) s += (s.empty() ? "" : ": ") + pointer;
    s += (s.empty() ? "" : ": ") + reason;
    constexpr std::size_t kMaxMessage = 480;
    if (s.size() > kMaxMessage) {
      std::size_t cut = kMaxMessage - 40;
      while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;
      s = s.substr(0, cut) + " ... (" + std::to_string(s.size() - cut) + " more bytes)";
    }
    return s;
  }
  std::string file_, pointer_, reason_;
};

/// An input accepted with a caveat (file, field, why): printed by the front ends as "warning: ...",
/// made an InputError by their strict option (`--strict`, Python `strict=True`).
struct InputWarning {
  std::string file, pointer, reason;
  /// "file: pointer: reason", the same shape as an InputError's message.
  std::string message() const { return InputError(file, pointer, reason).what(); }
  [[noreturn]] void raise() const { throw InputError(file, pointer, reason); }
};

}  // namespace rcgain
