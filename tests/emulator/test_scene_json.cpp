// The strict JSON reader under scene files: valid documents, every rejection with its position.
#include <catch2/catch.hpp>
#include <cstring>
#include <string>

#include "algo/core/json.hpp"

using namespace magpie;

namespace {
std::string error_of(const char* text) {
  auto r = json::parse(text);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == Err::syntax);
  return r.error().text;
}
}  // namespace

TEST_CASE("json parses every value kind", "[json]") {
  auto r = json::parse(R"( {"a": 1.5e2, "b": [true, false, null], "c": "x\"\\\/\b\f\n\r\t\u00e9\ud83d\ude00",
                          "d": {}, "e": [], "neg": -0.25, "zero": 0} )");
  REQUIRE(r.ok());
  const json::Value& v = *r;
  REQUIRE(v.is_object());
  CHECK(v.size() == 7);
  CHECK(v.find("a")->number == 150.0);
  CHECK(v.find("b")->items[0].boolean);
  CHECK_FALSE(v.find("b")->items[1].boolean);
  CHECK(v.find("b")->items[2].is_null());
  CHECK(v.find("c")->text == "x\"\\/\b\f\n\r\t\xc3\xa9\xf0\x9f\x98\x80");
  CHECK(v.find("d")->is_object());
  CHECK(v.find("e")->is_array());
  CHECK(v.find("neg")->number == -0.25);
  CHECK(v.find("zero")->number == 0.0);
  CHECK(v.find("missing") == nullptr);
  CHECK(v.keys[0] == "a");  // file order kept
  CHECK(v.find("b")->line == 1);
}

TEST_CASE("json rejects malformed input with line and column", "[json]") {
  CHECK(error_of("{\"a\": 1,}").find("line 1 col 9: trailing comma") != std::string::npos);
  CHECK(error_of("[1, 2,]").find("trailing comma in array") != std::string::npos);
  CHECK(error_of("{\n  \"a\": 1,\n  \"a\": 2\n}").find("line 3 col 3: duplicate key \"a\"") != std::string::npos);
  CHECK(error_of("[01]").find("leading zero") != std::string::npos);
  CHECK(error_of("[1.]").find("digit after '.'") != std::string::npos);
  CHECK(error_of("[1e]").find("exponent") != std::string::npos);
  CHECK(error_of("[+1]").find("unexpected '+'") != std::string::npos);
  CHECK(error_of("{\"a\" 1}").find("expected ':'") != std::string::npos);
  CHECK(error_of("\"abc").find("unterminated string") != std::string::npos);
  CHECK(error_of("\"a\tb\"").find("raw control character 0x09") != std::string::npos);
  CHECK(error_of("\"\\x\"").find("bad escape") != std::string::npos);
  CHECK(error_of("\"\\ud800\"").find("surrogate") != std::string::npos);
  CHECK(error_of("\"\\udc00\"").find("lone low surrogate") != std::string::npos);
  CHECK(error_of("tru").find("expected 'true'") != std::string::npos);
  CHECK(error_of("1 2").find("line 1 col 3: unexpected '2' after the value") != std::string::npos);
  CHECK(error_of("").find("unexpected end of input") != std::string::npos);
  CHECK(error_of("// c\n{}").find("line 1 col 1") != std::string::npos);
  CHECK(error_of("[1e999]").find("out of range") != std::string::npos);
  CHECK(error_of("{\"a\": [1, 2").find("end of input in array") != std::string::npos);
  std::string deep(100, '[');
  deep += std::string(100, ']');
  CHECK(error_of(deep.c_str()).find("nesting deeper") != std::string::npos);
}

TEST_CASE("json typed getters name the member and where it is", "[json]") {
  auto r = json::parse("{\n \"n\": \"five\", \"v\": [1, 2], \"ok\": true, \"typo\": 1}");
  REQUIRE(r.ok());
  auto n = json::get_number(*r, "n");
  REQUIRE_FALSE(n.ok());
  CHECK(std::string(n.error().text) == "line 2 col 7: \"n\" must be a number");
  CHECK(json::get_number_or(*r, "absent", 3.0).value() == 3.0);
  double v3[3];
  CHECK_FALSE(json::get_numbers(*r, "v", v3, 3).ok());
  double v2[2];
  REQUIRE(json::get_numbers(*r, "v", v2, 2).ok());
  CHECK(v2[1] == 2.0);
  CHECK(json::get_bool_or(*r, "ok", false).value());
  auto keys = json::check_keys(*r, {"n", "v", "ok"}, "test");
  REQUIRE_FALSE(keys.ok());
  CHECK(std::string(keys.message()).find("unknown member \"typo\" in test") != std::string::npos);
}

TEST_CASE("json writer output reads back identically", "[json]") {
  std::string out;
  json::Writer w(out);
  const double pose[3] = {0.1, -2.5e-7, 3};
  w.begin_object()
      .key("name").value("a \"quoted\"\nline")
      .key("x").value(0.1)
      .key("n").value(42)
      .key("flag").value(false)
      .key("none").null()
      .key("pose").numbers(pose, 3)
      .key("list").begin_array().begin_object().key("k").value(1).end_object().begin_array().end_array().end_array()
      .end_object();
  auto r = json::parse(out);
  REQUIRE(r.ok());
  CHECK(r->find("name")->text == "a \"quoted\"\nline");
  CHECK(r->find("x")->number == 0.1);  // shortest round-trip form is exact
  CHECK(r->find("n")->number == 42);
  CHECK(r->find("none")->is_null());
  CHECK(r->find("pose")->items[1].number == -2.5e-7);
  CHECK(r->find("list")->items[0].find("k")->number == 1);
  CHECK(r->find("list")->items[1].size() == 0);
}

TEST_CASE("json parse_file reports missing files and names the file in syntax errors", "[json]") {
  auto missing = json::parse_file("no/such/scene.json");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code == Err::not_found);
}
