// lwit_io's JSON reader (strict, with line:column errors) and writer.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "json.h"

namespace {

std::string parse_error(const std::string& text) {
  lwit_io::JsonValue v;
  std::string error;
  CHECK_FALSE(lwit_io::parse_json(text, "t.json", &v, &error));
  CHECK(error.find('\n') == std::string::npos);
  return error;
}

}  // namespace

TEST_CASE("parses every JSON value type") {
  lwit_io::JsonValue v;
  std::string error;
  REQUIRE(lwit_io::parse_json(
      "{\"s\": \"a\\\"b\\\\c\\n\\u00e9\\ud83d\\ude00\", \"n\": -1.5e3, \"i\": 0, \"t\": true,\n"
      " \"f\": false, \"z\": null, \"a\": [1, [2, {}], []], \"o\": {\"k\": \"v\"}}",
      "t.json", &v, &error));
  REQUIRE(v.is_object());
  CHECK(v.find("s")->string == "a\"b\\c\n\xc3\xa9\xf0\x9f\x98\x80");
  CHECK(v.find("n")->number == -1500.0);
  CHECK(v.find("i")->number == 0.0);
  CHECK(v.find("t")->boolean);
  CHECK(v.find("f")->type == lwit_io::JsonValue::Type::kBool);
  CHECK(v.find("z")->type == lwit_io::JsonValue::Type::kNull);
  CHECK(v.find("a")->array.size() == 3);
  CHECK(v.find("a")->array[1].array[1].is_object());
  CHECK(v.find("o")->find("k")->string == "v");
  CHECK(v.find("missing") == nullptr);
  CHECK(v.find("f")->line == 2);
  CHECK(v.find("f")->column == 7);
}

TEST_CASE("malformed JSON is refused with line and column") {
  CHECK(parse_error("{\"a\": 1,\n  \"b\" 2}") == "t.json:2:7: expected ':' after the key \"b\"");
  CHECK(parse_error("[1, 2") == "t.json:1:6: expected ',' or ']' in the array");
  CHECK(parse_error("{\"a\": tru}") == "t.json:1:7: unexpected character 't', expected a value");
  CHECK(parse_error("") == "t.json:1:1: unexpected end of input, expected a value");
  CHECK(parse_error("\"abc") == "t.json:1:5: unterminated string");
  CHECK(parse_error("{\"a\": 1} x") == "t.json:1:10: unexpected text after the JSON value");
  CHECK(parse_error("{\"a\": 1, \"a\": 2}") == "t.json:1:13: duplicate key \"a\"");
  CHECK(parse_error("[01]").find("unexpected text") == std::string::npos);  // 0 then '1'
  CHECK(parse_error("[1.]") == "t.json:1:4: bad number (digit expected after '.')");
  CHECK(parse_error("[\"\\x\"]") == "t.json:1:5: unknown escape '\\x'");
  CHECK(parse_error("[\"a\tb\"]") == "t.json:1:4: control character in a string (escape it)");
  CHECK(parse_error("{,}") == "t.json:1:2: expected a string key in the object");
  CHECK(parse_error("[\"\\ud800\"]").find("surrogate") != std::string::npos);
  CHECK(parse_error(std::string(100, '[')).find("nesting deeper") != std::string::npos);
}

// Found by fuzz/fuzz_json.cpp: keys and characters from the input were echoed raw, so an
// escaped newline in a key broke the message over two lines.
TEST_CASE("refusals stay on one line whatever they echo from the input") {
  const std::string cases[] = {"{\"a\\nb\": 1, \"a\\nb\": 2}", "{\"a\\nb\" 1}", "[\"\\\n\"]",
                               std::string("[\x01]"), "[\"\\\x1b\"]"};
  for (const std::string& text : cases) {
    const std::string error = parse_error(text);
    CHECK(!error.empty());
    CHECK(error.find_first_of("\n\r\x01\x1b") == std::string::npos);
  }
}

TEST_CASE("writer: commas, escapes, %.9g floats that round-trip") {
  const float p[3] = {0.1f, 1.0f / 3.0f, 1e-20f};
  lwit_io::JsonWriter w;
  w.begin_object().key("t").value(3).key("action").value("Move\"Ahead").key("p").floats(p, 3);
  w.key("none").null().key("ok").value(true).key("e").begin_array().end_array();
  w.key("nan").value(std::nanf("")).end_object();
  CHECK(w.str() == "{\"t\": 3, \"action\": \"Move\\\"Ahead\", \"p\": [0.100000001, 0.333333343, "
                   "9.99999968e-21], \"none\": null, \"ok\": true, \"e\": [], \"nan\": null}");
  lwit_io::JsonValue v;
  std::string error;
  REQUIRE(lwit_io::parse_json(w.str(), "w", &v, &error));
  for (int i = 0; i < 3; ++i) {
    CHECK(static_cast<float>(v.find("p")->array[static_cast<std::size_t>(i)].number) == p[i]);
  }
  CHECK(lwit_io::json_quote(std::string("a\x01", 2)) == "\"a\\u0001\"");
}
