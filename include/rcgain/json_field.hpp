// Validated reading of JSON input: every accessor knows the file and the JSON pointer of the value
// it reads, so every rejection names both (DEVELOPERS.md, "Bad input").
#pragma once

#include <array>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rcgain/error.hpp"

namespace rcgain {

/// A JSON value at a known place: file + JSON pointer.
class Field {
 public:
  Field(const nlohmann::json& value, std::string file, std::string pointer = "")
      : j_(&value), file_(std::move(file)), pointer_(std::move(pointer)) {}

  const nlohmann::json& json() const { return *j_; }
  const std::string& file() const { return file_; }
  const std::string& pointer() const { return pointer_; }

  /// Throws InputError naming this field.
  [[noreturn]] void fail(const std::string& reason) const;

  bool is_object() const { return j_->is_object(); }
  bool is_array() const { return j_->is_array(); }
  bool is_number() const { return j_->is_number(); }
  bool is_string() const { return j_->is_string(); }
  bool has(const std::string& key) const { return j_->is_object() && j_->contains(key); }

  /// Member `key` of an object; fails when this is not an object or the member is missing.
  Field at(const std::string& key) const;
  /// Member `key` when present.
  std::optional<Field> find(const std::string& key) const;
  /// Element `i` of an array.
  Field at(std::size_t i) const;
  std::size_t size() const;  // of an array (fails otherwise)

  /// Fails unless this is an object whose keys all belong to `allowed`.
  void allow_only(std::initializer_list<const char*> allowed) const;

  double number() const;           ///< a finite number
  double nonnegative() const;      ///< a finite number ≥ 0
  double positive() const;         ///< a finite number > 0
  int integer() const;             ///< an integral number
  std::string string() const;
  std::vector<double> numbers() const;  ///< an array of finite numbers
  template <std::size_t N>
  std::array<double, N> numbers() const {
    auto v = numbers();
    if (v.size() != N) fail("must be an array of " + std::to_string(N) + " numbers, got " + std::to_string(v.size()));
    std::array<double, N> a{};
    for (std::size_t i = 0; i < N; ++i) a[i] = v[i];
    return a;
  }

 private:
  const nlohmann::json* j_;
  std::string file_, pointer_;
};

/// Escapes a key for use in a JSON pointer (RFC 6901: ~ → ~0, / → ~1).
std::string pointer_escape(const std::string& key);

/// The deepest nesting of arrays and objects a document may have: far deeper than any rcgain
/// document (its deepest is 6 levels), far shallower than what overflows a recursive reader.
inline constexpr int kMaxJsonDepth = 256;

/// Parses JSON text; syntax errors become InputError naming the file and the byte offset; a
/// document nested deeper than kMaxJsonDepth is refused as it is read.
nlohmann::json parse_json(const std::string& text, const std::string& file);

/// j as text (indent < 0: one line), every string that is not valid UTF-8 (a file name in another
/// encoding) written with U+FFFD for its bad bytes instead of nlohmann's type_error 316: every
/// document rcgain writes or hashes goes through here. Valid UTF-8 is written unchanged.
std::string dump_json(const nlohmann::json& j, int indent = -1);

}  // namespace rcgain
