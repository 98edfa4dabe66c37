// lwit_io's JSON reader (strict, with line:column errors) and writer.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "json.h"
#include "text.h"

namespace {

std::string parse_error(const std::string& text) {
  lwit_io::JsonDocument v;
  std::string error;
  CHECK_FALSE(lwit_io::parse_json(text, "t.json", &v, &error));
  CHECK(error.find('\n') == std::string::npos);
  return error;
}

}  // namespace

TEST_CASE("parses every JSON value type") {
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE(lwit_io::parse_json(
      "{\"s\": \"a\\\"b\\\\c\\n\\u00e9\\ud83d\\ude00\", \"n\": -1.5e3, \"i\": 0, \"t\": true,\n"
      " \"f\": false, \"z\": null, \"a\": [1, [2, {}], []], \"o\": {\"k\": \"v\"}}",
      "t.json", &doc, &error));
  const lwit_io::JsonValue v = doc.root();
  REQUIRE(v.is_object());
  CHECK(v.size() == 8);
  CHECK(v.find("s").string() == "a\"b\\c\n\xc3\xa9\xf0\x9f\x98\x80");
  CHECK(v.find("n").number() == -1500.0);
  CHECK(v.find("i").number() == 0.0);
  CHECK(v.find("t").boolean());
  CHECK(v.find("f").type() == lwit_io::JsonValue::Type::kBool);
  CHECK(v.find("z").type() == lwit_io::JsonValue::Type::kNull);
  CHECK(v.find("a").size() == 3);
  CHECK(v.find("a").at(1).at(1).is_object());
  CHECK(v.find("a").at(2).is_array());
  CHECK_FALSE(v.find("a").at(3).valid());
  CHECK(v.find("o").find("k").string() == "v");
  CHECK_FALSE(v.find("missing").valid());
  CHECK(v.find("f").line() == 2);
  CHECK(v.find("f").column() == 7);
  std::string keys;
  for (const lwit_io::JsonMember& m : v.members()) keys += std::string(m.name()) + ",";
  CHECK(keys == "s,n,i,t,f,z,a,o,");
  double sum = 0;
  for (lwit_io::JsonValue e : v.find("a").elements()) sum += e.is_array() ? e.size() : e.number();
  CHECK(sum == 1 + 2 + 0);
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

TEST_CASE("writer: commas, escapes, %.9g floats that round-trip") {
  const float p[3] = {0.1f, 1.0f / 3.0f, 1e-20f};
  lwit_io::JsonWriter w;
  w.begin_object().key("t").value(3).key("action").value("Move\"Ahead").key("p").floats(p, 3);
  w.key("none").null().key("ok").value(true).key("e").begin_array().end_array();
  w.key("nan").value(std::nanf("")).end_object();
  CHECK(w.str() == "{\"t\": 3, \"action\": \"Move\\\"Ahead\", \"p\": [0.100000001, 0.333333343, "
                   "9.99999968e-21], \"none\": null, \"ok\": true, \"e\": [], \"nan\": null}");
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE(lwit_io::parse_json(w.str(), "w", &doc, &error));
  for (int i = 0; i < 3; ++i) {
    CHECK(static_cast<float>(doc.root().find("p").at(static_cast<std::size_t>(i)).number()) == p[i]);
  }
  CHECK(lwit_io::json_quote(std::string("a\x01", 2)) == "\"a\\u0001\"");
}

TEST_CASE("strings: NUL and invalid UTF-8 are refused, echoed keys are escaped") {
  CHECK(parse_error("{\"goal\": \"Put\\u0000 the apple\"}") ==
        "t.json:1:14: \\u0000 (NUL) in a string");
  CHECK(parse_error("[\"a\xff\"]") == "t.json:1:4: invalid UTF-8 in a string");
  CHECK(parse_error("[\"\xc0\xaf\"]").find("invalid UTF-8") != std::string::npos);      // overlong
  CHECK(parse_error("[\"\xed\xa0\x80\"]").find("invalid UTF-8") != std::string::npos);  // surrogate
  CHECK(parse_error("[\"\xf4\x90\x80\x80\"]").find("invalid UTF-8") != std::string::npos);
  CHECK(parse_error("[\"\xe2\x82\"]").find("invalid UTF-8") != std::string::npos);  // truncated
  // A duplicate key holding a newline and an escape sequence: one line, escaped.
  const std::string e = parse_error("{\"a\\nb\\u001b[31m\": 1, \"a\\nb\\u001b[31m\": 2}");
  CHECK(e == "t.json:1:39: duplicate key \"a\\nb\\x1b[31m\"");
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE(lwit_io::parse_json("[\"\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80\"]", "t", &doc, &error));
  CHECK(doc.root().at(0).string() == "\xc3\xa9\xe2\x82\xac\xf0\x9f\x98\x80");
}

TEST_CASE("numbers out of a double's range are refused") {
  CHECK(parse_error("[1e400]") == "t.json:1:2: number out of range: 1e400");
  CHECK(parse_error("[-1e999]").find("out of range") != std::string::npos);
}

TEST_CASE("memory is a small factor of the text, and the duplicate-key check is linear") {
  // 10 MB of [0,0,...]: the old tree of values took ~890 MB for this.
  std::string text = "[";
  text.reserve(10u << 20);
  while (text.size() < (10u << 20)) text += "0,";
  text += "0]";
  text.shrink_to_fit();
  const std::size_t bytes = text.size();
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE(lwit_io::parse_json(std::move(text), "big", &doc, &error));
  CHECK(doc.root().size() == bytes / 2);
  CHECK(lwit_io::json_memory_bytes(doc) < 7 * bytes + 4096);  // 12-byte nodes per 2-byte value

  // 200,000 distinct keys (49 s with the old quadratic check); then one repeat.
  std::string obj = "{";
  for (int i = 0; i < 200000; ++i) obj += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":0";
  const std::string dup = obj + ",\"k123\":1}";
  obj += "}";
  REQUIRE(lwit_io::parse_json(obj, "keys", &doc, &error));
  CHECK(doc.root().size() == 200000);
  CHECK(doc.root().find("k199999").valid());
  CHECK(parse_error(dup).find("duplicate key \"k123\"") != std::string::npos);
}

TEST_CASE("text: UTF-8 validity and one-line escaping") {
  CHECK(lwit_io::is_valid_utf8("plain \xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"));
  CHECK_FALSE(lwit_io::is_valid_utf8("\xc3"));
  CHECK_FALSE(lwit_io::is_valid_utf8("\xc1\xbf"));          // overlong
  CHECK_FALSE(lwit_io::is_valid_utf8("\xed\xbf\xbf"));      // surrogate
  CHECK_FALSE(lwit_io::is_valid_utf8("\xf5\x80\x80\x80"));  // above U+10FFFF
  CHECK(lwit_io::escape_for_line("a\nb\tc\\d\x1b[0m\x7f") == "a\\nb\\tc\\\\d\\x1b[0m\\x7f");
  CHECK(lwit_io::escape_for_line("\xc2\x85|\xe2\x80\xa8|\xff|\xc3\xa9") == "\\u{0085}|\\u{2028}|\\xff|\xc3\xa9");
  CHECK(lwit_io::quoted(std::string("k\0y", 3)) == "'k\\x00y'");
}
