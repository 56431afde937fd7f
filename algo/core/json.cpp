#include "algo/core/json.hpp"

#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace magpie::json {

const char* type_name(Type t) {
  switch (t) {
    case Type::null: return "null";
    case Type::boolean: return "bool";
    case Type::number: return "number";
    case Type::string: return "string";
    case Type::array: return "array";
    case Type::object: return "object";
  }
  return "?";
}

const Value* Value::find(std::string_view key) const {
  if (type != Type::object) return nullptr;
  for (std::size_t i = 0; i < keys.size(); ++i)
    if (keys[i] == key) return &items[i];
  return nullptr;
}

namespace {

// Recursive descent over the text; tracks line/column for every error.
class Parser {
 public:
  Parser(std::string_view s, const ParseLimits& lim) : s_(s), lim_(lim) {}

  Result<Value> run() {
    Value v;
    skip_ws();
    MAGPIE_TRY(parse_value(v, 0));
    skip_ws();
    if (pos_ < s_.size()) return fail("unexpected '%c' after the value", s_[pos_]);
    return v;
  }

 private:
  Error fail(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    char msg[96];
    va_list ap;
    va_start(ap, fmt);
    std::vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    return Error::make(Err::syntax, "line %d col %d: %s", line_, col_, msg);
  }
  bool at_end() const { return pos_ >= s_.size(); }
  char peek() const { return at_end() ? '\0' : s_[pos_]; }
  void advance() {
    if (s_[pos_] == '\n') {
      ++line_;
      col_ = 1;
    } else {
      ++col_;
    }
    ++pos_;
  }
  void skip_ws() {
    while (!at_end() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) advance();
  }
  Status expect_word(const char* w) {
    for (const char* p = w; *p; ++p) {
      if (peek() != *p) return fail("invalid literal (expected '%s')", w);
      advance();
    }
    return {};
  }

  Status parse_value(Value& v, int depth) {
    if (depth > lim_.max_depth) return fail("nesting deeper than %d", lim_.max_depth);
    v.line = line_;
    v.column = col_;
    if (at_end()) return fail("unexpected end of input, expected a value");
    const char c = peek();
    switch (c) {
      case '{': return parse_object(v, depth);
      case '[': return parse_array(v, depth);
      case '"': v.type = Type::string; return parse_string(v.text);
      case 't': v.type = Type::boolean; v.boolean = true; return expect_word("true");
      case 'f': v.type = Type::boolean; v.boolean = false; return expect_word("false");
      case 'n': v.type = Type::null; return expect_word("null");
      default:
        if (c == '-' || (c >= '0' && c <= '9')) return parse_number(v);
        return fail("unexpected '%c', expected a value", c);
    }
  }

  Status parse_object(Value& v, int depth) {
    v.type = Type::object;
    advance();  // {
    skip_ws();
    if (peek() == '}') {
      advance();
      return {};
    }
    for (;;) {
      skip_ws();
      if (peek() != '"') return fail("%s", at_end() ? "unexpected end of input in object" : "expected a member name");
      const int kl = line_, kc = col_;
      std::string key;
      MAGPIE_TRY(parse_string(key));
      for (const auto& k : v.keys)
        if (k == key) {
          line_ = kl;
          col_ = kc;
          return fail("duplicate key \"%.40s\"", key.c_str());
        }
      skip_ws();
      if (peek() != ':') return fail("expected ':' after member name");
      advance();
      skip_ws();
      v.keys.push_back(std::move(key));
      v.items.emplace_back();
      MAGPIE_TRY(parse_value(v.items.back(), depth + 1));
      skip_ws();
      if (peek() == ',') {
        advance();
        skip_ws();
        if (peek() == '}') return fail("trailing comma in object");
        continue;
      }
      if (peek() == '}') {
        advance();
        return {};
      }
      return fail("%s", at_end() ? "unexpected end of input in object" : "expected ',' or '}'");
    }
  }

  Status parse_array(Value& v, int depth) {
    v.type = Type::array;
    advance();  // [
    skip_ws();
    if (peek() == ']') {
      advance();
      return {};
    }
    for (;;) {
      skip_ws();
      v.items.emplace_back();
      MAGPIE_TRY(parse_value(v.items.back(), depth + 1));
      skip_ws();
      if (peek() == ',') {
        advance();
        skip_ws();
        if (peek() == ']') return fail("trailing comma in array");
        continue;
      }
      if (peek() == ']') {
        advance();
        return {};
      }
      return fail("%s", at_end() ? "unexpected end of input in array" : "expected ',' or ']'");
    }
  }

  Result<unsigned> hex4() {
    unsigned u = 0;
    for (int i = 0; i < 4; ++i) {
      const char h = peek();
      unsigned d;
      if (h >= '0' && h <= '9') d = static_cast<unsigned>(h - '0');
      else if (h >= 'a' && h <= 'f') d = static_cast<unsigned>(h - 'a' + 10);
      else if (h >= 'A' && h <= 'F') d = static_cast<unsigned>(h - 'A' + 10);
      else return fail("bad \\u escape (need 4 hex digits)");
      u = u * 16 + d;
      advance();
    }
    return u;
  }

  static void put_utf8(std::string& out, unsigned cp) {
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else if (cp < 0x10000) {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (cp >> 18));
      out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
  }

  Status parse_string(std::string& out) {
    advance();  // opening quote
    for (;;) {
      if (at_end()) return fail("unterminated string");
      const auto c = static_cast<unsigned char>(peek());
      if (c == '"') {
        advance();
        return {};
      }
      if (c < 0x20) return fail("raw control character 0x%02x in string", c);
      if (c != '\\') {
        out += static_cast<char>(c);
        advance();
        continue;
      }
      advance();  // backslash
      if (at_end()) return fail("unterminated escape");
      const char e = peek();
      advance();
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          auto hi = hex4();
          if (!hi) return hi.error();
          unsigned cp = *hi;
          if (cp >= 0xDC00 && cp <= 0xDFFF) return fail("lone low surrogate \\u%04x", cp);
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (peek() != '\\') return fail("high surrogate \\u%04x not followed by a low one", cp);
            advance();
            if (peek() != 'u') return fail("high surrogate \\u%04x not followed by a low one", cp);
            advance();
            auto lo = hex4();
            if (!lo) return lo.error();
            if (*lo < 0xDC00 || *lo > 0xDFFF) return fail("high surrogate followed by \\u%04x", *lo);
            cp = 0x10000 + ((cp - 0xD800) << 10) + (*lo - 0xDC00);
          }
          put_utf8(out, cp);
          break;
        }
        default: return fail("bad escape '\\%c'", e);
      }
    }
  }

  Status parse_number(Value& v) {
    const std::size_t start = pos_;
    if (peek() == '-') advance();
    if (peek() == '0') {
      advance();
      if (peek() >= '0' && peek() <= '9') return fail("leading zero in number");
    } else if (peek() >= '1' && peek() <= '9') {
      while (peek() >= '0' && peek() <= '9') advance();
    } else {
      return fail("expected a digit");
    }
    if (peek() == '.') {
      advance();
      if (!(peek() >= '0' && peek() <= '9')) return fail("expected a digit after '.'");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    if (peek() == 'e' || peek() == 'E') {
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (!(peek() >= '0' && peek() <= '9')) return fail("expected a digit in exponent");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    double d = 0;
    const auto r = std::from_chars(s_.data() + start, s_.data() + pos_, d);
    if (r.ec != std::errc() || !std::isfinite(d)) return fail("number out of range");
    v.type = Type::number;
    v.number = d;
    return {};
  }

  std::string_view s_;
  ParseLimits lim_;
  std::size_t pos_ = 0;
  int line_ = 1, col_ = 1;
};

Error member_error(const Value& obj, std::string_view key, const char* what) {
  const Value* v = obj.find(key);
  const int line = v ? v->line : obj.line, col = v ? v->column : obj.column;
  return Error::make(Err::bad_argument, "line %d col %d: \"%.*s\" %s", line, col, static_cast<int>(key.size()),
                     key.data(), what);
}

}  // namespace

Result<Value> parse(std::string_view text, const ParseLimits& lim) {
  if (text.size() > lim.max_bytes) return Error::make(Err::out_of_range, "JSON text of %zu bytes over limit", text.size());
  return Parser(text, lim).run();
}

Result<Value> parse_file(const std::string& path, const ParseLimits& lim) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Error::make(Err::not_found, "cannot open %s", path.c_str());
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return Error::make(Err::io, "read failed: %s", path.c_str());
  const std::string text = ss.str();
  auto r = parse(text, lim);
  if (!r) {
    // Keep the file name in front so the message alone points at the problem.
    const char* slash = std::strrchr(path.c_str(), '/');
    return Error::make(r.error().code, "%s: %s", slash ? slash + 1 : path.c_str(), r.error().text);
  }
  return r;
}

Result<double> get_number(const Value& obj, std::string_view key) {
  const Value* v = obj.find(key);
  if (!v) return member_error(obj, key, "missing (need a number)");
  if (!v->is_number()) return member_error(obj, key, "must be a number");
  return v->number;
}

Result<double> get_number_or(const Value& obj, std::string_view key, double fallback) {
  if (!obj.find(key)) return fallback;
  return get_number(obj, key);
}

Result<std::string> get_string(const Value& obj, std::string_view key) {
  const Value* v = obj.find(key);
  if (!v) return member_error(obj, key, "missing (need a string)");
  if (!v->is_string()) return member_error(obj, key, "must be a string");
  return v->text;
}

Result<std::string> get_string_or(const Value& obj, std::string_view key, std::string_view fallback) {
  if (!obj.find(key)) return std::string(fallback);
  return get_string(obj, key);
}

Result<bool> get_bool_or(const Value& obj, std::string_view key, bool fallback) {
  const Value* v = obj.find(key);
  if (!v) return fallback;
  if (!v->is_bool()) return member_error(obj, key, "must be true or false");
  return v->boolean;
}

Status get_numbers(const Value& obj, std::string_view key, double* out, std::size_t n) {
  const Value* v = obj.find(key);
  char what[48];
  std::snprintf(what, sizeof what, "must be an array of %zu numbers", n);
  if (!v) return member_error(obj, key, what);
  if (!v->is_array() || v->size() != n) return member_error(obj, key, what);
  for (std::size_t i = 0; i < n; ++i) {
    if (!v->items[i].is_number()) return member_error(obj, key, what);
    out[i] = v->items[i].number;
  }
  return {};
}

Status check_keys(const Value& obj, std::initializer_list<std::string_view> allowed, const char* where) {
  if (!obj.is_object())
    return Error::make(Err::bad_argument, "line %d col %d: %s must be an object", obj.line, obj.column, where);
  for (std::size_t i = 0; i < obj.keys.size(); ++i) {
    bool known = false;
    for (auto a : allowed) known = known || a == obj.keys[i];
    if (!known)
      return Error::make(Err::bad_argument, "line %d col %d: unknown member \"%.40s\" in %s", obj.items[i].line,
                         obj.items[i].column, obj.keys[i].c_str(), where);
  }
  return {};
}

// ---- writer --------------------------------------------------------------------------------
void Writer::newline() {
  if (!pretty_) return;
  out_ += '\n';
  out_.append(static_cast<std::size_t>(depth_) * 2, ' ');
}

void Writer::before_value() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (depth_ == 0) return;
  if (!first_) out_ += ',';
  first_ = false;
  newline();
}

Writer& Writer::begin_object() {
  before_value();
  out_ += '{';
  ++depth_;
  first_ = true;
  return *this;
}

Writer& Writer::end_object() {
  --depth_;
  if (!first_) newline();
  out_ += '}';
  first_ = false;
  return *this;
}

Writer& Writer::begin_array() {
  before_value();
  out_ += '[';
  ++depth_;
  first_ = true;
  return *this;
}

Writer& Writer::end_array() {
  --depth_;
  if (!first_) newline();
  out_ += ']';
  first_ = false;
  return *this;
}

Writer& Writer::key(std::string_view k) {
  before_value();
  write_string(k);
  out_ += pretty_ ? ": " : ":";
  after_key_ = true;
  return *this;
}

Writer& Writer::value(double v) {
  if (!std::isfinite(v)) return null();
  before_value();
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out_.append(buf, r.ptr);
  return *this;
}

Writer& Writer::value(long long v) {
  before_value();
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out_.append(buf, r.ptr);
  return *this;
}

Writer& Writer::value(bool v) {
  before_value();
  out_ += v ? "true" : "false";
  return *this;
}

Writer& Writer::numbers(const double* v, std::size_t n) {
  before_value();
  out_ += '[';
  for (std::size_t i = 0; i < n; ++i) {
    if (i) out_ += pretty_ ? ", " : ",";
    if (!std::isfinite(v[i])) {
      out_ += "null";
      continue;
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v[i]);
    out_.append(buf, r.ptr);
  }
  out_ += ']';
  return *this;
}

Writer& Writer::null() {
  before_value();
  out_ += "null";
  return *this;
}

Writer& Writer::value(std::string_view s) {
  before_value();
  write_string(s);
  return *this;
}

void Writer::write_string(std::string_view s) {
  out_ += '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out_ += "\\\""; break;
      case '\\': out_ += "\\\\"; break;
      case '\n': out_ += "\\n"; break;
      case '\r': out_ += "\\r"; break;
      case '\t': out_ += "\\t"; break;
      default:
        if (c < 0x20) {
          char esc[8];
          std::snprintf(esc, sizeof esc, "\\u%04x", c);
          out_ += esc;
        } else {
          out_ += ch;
        }
    }
  }
  out_ += '"';
}

}  // namespace magpie::json
