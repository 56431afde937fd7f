// A small strict JSON reader (RFC 8259: objects, arrays, numbers, strings, true/false/null)
// and a tiny writer. Used for scene files, grasp files and configuration read at init, never
// on a control-rate path (it allocates). Errors carry the line and column of the bad byte.
#pragma once
#include <cstddef>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.hpp"

namespace magpie::json {

enum class Type { null, boolean, number, string, array, object };
const char* type_name(Type t);

struct Value {
  Type type = Type::null;
  bool boolean = false;
  double number = 0;
  std::string text;                // string value
  std::vector<Value> items;        // array elements, or object member values
  std::vector<std::string> keys;   // object member names, parallel to items (file order)
  int line = 0, column = 0;        // where the value starts (1-based), for consumers' errors

  bool is_null() const { return type == Type::null; }
  bool is_bool() const { return type == Type::boolean; }
  bool is_number() const { return type == Type::number; }
  bool is_string() const { return type == Type::string; }
  bool is_array() const { return type == Type::array; }
  bool is_object() const { return type == Type::object; }
  std::size_t size() const { return items.size(); }
  // Object member by name; nullptr when absent or when this is not an object.
  const Value* find(std::string_view key) const;
};

struct ParseLimits {
  int max_depth = 64;
  std::size_t max_bytes = 64u << 20;
};

// Whole text must be exactly one JSON value (whitespace around it allowed). Duplicate object
// keys, trailing commas, comments, leading zeros, bad escapes, raw control characters in
// strings and lone surrogates are errors (Err::syntax, "line L col C: ...").
Result<Value> parse(std::string_view text, const ParseLimits& lim = {});
// Reads and parses a file; I/O problems give not_found / io, syntax errors name the file.
Result<Value> parse_file(const std::string& path, const ParseLimits& lim = {});

// Typed access for consumers that want errors naming the member and its position.
Result<double> get_number(const Value& obj, std::string_view key);
Result<double> get_number_or(const Value& obj, std::string_view key, double fallback);
Result<std::string> get_string(const Value& obj, std::string_view key);
Result<std::string> get_string_or(const Value& obj, std::string_view key, std::string_view fallback);
Result<bool> get_bool_or(const Value& obj, std::string_view key, bool fallback);
// Fills out[0..n) from an array member of exactly n numbers.
Status get_numbers(const Value& obj, std::string_view key, double* out, std::size_t n);
// Rejects members not in `allowed` (catches typos in hand-written files).
Status check_keys(const Value& obj, std::initializer_list<std::string_view> allowed, const char* where);

// Minimal streaming writer: appends compact or indented JSON to a string. The caller nests
// begin/end calls correctly; commas and escaping are handled here.
class Writer {
 public:
  explicit Writer(std::string& out, bool pretty = true) : out_(out), pretty_(pretty) {}
  Writer& begin_object();
  Writer& end_object();
  Writer& begin_array();
  Writer& end_array();
  Writer& key(std::string_view k);
  Writer& value(double v);  // shortest round-trip form; non-finite written as null
  Writer& value(long long v);
  Writer& value(int v) { return value(static_cast<long long>(v)); }
  Writer& value(bool v);
  Writer& value(std::string_view s);
  Writer& value(const char* s) { return value(std::string_view(s)); }
  Writer& null();
  Writer& numbers(const double* v, std::size_t n);  // a one-line array of numbers

 private:
  void before_value();
  void newline();
  void write_string(std::string_view s);
  std::string& out_;
  bool pretty_;
  int depth_ = 0;
  bool first_ = true;       // no element yet at this depth
  bool after_key_ = false;  // a key was just written
};

}  // namespace magpie::json
