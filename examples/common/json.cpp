#include "json.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "file_util.h"

namespace lwit_io {
namespace {

constexpr int kMaxDepth = 64;

class Parser {
 public:
  Parser(const std::string& text, const std::string& name) : s_(text), name_(name) {}

  bool parse(JsonValue* out, std::string* error) {
    error_ = error;
    skip_space();
    if (!parse_value(out, 0)) return false;
    skip_space();
    if (i_ != s_.size()) return fail("unexpected text after the JSON value");
    return true;
  }

 private:
  bool fail(const std::string& why) {
    *error_ = name_ + ":" + std::to_string(line_) + ":" + std::to_string(i_ - line_start_ + 1) +
              ": " + why;
    return false;
  }
  // c as it may appear in a one-line message (control characters escaped).
  static std::string shown(char c) {
    const std::string q = json_quote(std::string(1, c));
    return q.substr(1, q.size() - 2);
  }
  char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  bool at_end() const { return i_ >= s_.size(); }
  void advance() {
    if (s_[i_] == '\n') {
      ++line_;
      line_start_ = i_ + 1;
    }
    ++i_;
  }
  void skip_space() {
    while (!at_end() && (peek() == ' ' || peek() == '\t' || peek() == '\n' || peek() == '\r')) advance();
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    if (s_.compare(i_, n, word) != 0) return false;
    i_ += n;
    return true;
  }

  bool parse_value(JsonValue* v, int depth) {
    if (depth > kMaxDepth) return fail("nesting deeper than " + std::to_string(kMaxDepth));
    v->line = line_;
    v->column = static_cast<int>(i_ - line_start_ + 1);
    if (at_end()) return fail("unexpected end of input, expected a value");
    const char c = peek();
    if (c == '{') return parse_object(v, depth);
    if (c == '[') return parse_array(v, depth);
    if (c == '"') {
      v->type = JsonValue::Type::kString;
      return parse_string(&v->string);
    }
    if (c == '-' || (c >= '0' && c <= '9')) return parse_number(v);
    if (literal("true")) { v->type = JsonValue::Type::kBool; v->boolean = true; return true; }
    if (literal("false")) { v->type = JsonValue::Type::kBool; v->boolean = false; return true; }
    if (literal("null")) { v->type = JsonValue::Type::kNull; return true; }
    return fail("unexpected character '" + shown(c) + "', expected a value");
  }

  bool parse_object(JsonValue* v, int depth) {
    v->type = JsonValue::Type::kObject;
    advance();  // {
    skip_space();
    if (peek() == '}') { advance(); return true; }
    while (true) {
      skip_space();
      if (peek() != '"') return fail("expected a string key in the object");
      std::string key;
      if (!parse_string(&key)) return false;
      for (const auto& member : v->object) {
        if (member.first == key) return fail("duplicate key " + json_quote(key));
      }
      skip_space();
      if (peek() != ':') return fail("expected ':' after the key " + json_quote(key));
      advance();
      skip_space();
      v->object.emplace_back(key, JsonValue());
      if (!parse_value(&v->object.back().second, depth + 1)) return false;
      skip_space();
      if (peek() == ',') { advance(); continue; }
      if (peek() == '}') { advance(); return true; }
      return fail("expected ',' or '}' in the object");
    }
  }

  bool parse_array(JsonValue* v, int depth) {
    v->type = JsonValue::Type::kArray;
    advance();  // [
    skip_space();
    if (peek() == ']') { advance(); return true; }
    while (true) {
      skip_space();
      v->array.emplace_back();
      if (!parse_value(&v->array.back(), depth + 1)) return false;
      skip_space();
      if (peek() == ',') { advance(); continue; }
      if (peek() == ']') { advance(); return true; }
      return fail("expected ',' or ']' in the array");
    }
  }

  static void append_utf8(uint32_t cp, std::string* out) {
    if (cp < 0x80) {
      out->push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  }

  bool parse_hex4(uint32_t* out) {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = peek();
      int d;
      if (c >= '0' && c <= '9') d = c - '0';
      else if (c >= 'a' && c <= 'f') d = c - 'a' + 10;
      else if (c >= 'A' && c <= 'F') d = c - 'A' + 10;
      else return fail("bad \\u escape (expected 4 hex digits)");
      v = v * 16 + static_cast<uint32_t>(d);
      advance();
    }
    *out = v;
    return true;
  }

  bool parse_string(std::string* out) {
    advance();  // opening quote
    out->clear();
    while (true) {
      if (at_end()) return fail("unterminated string");
      const unsigned char c = static_cast<unsigned char>(peek());
      if (c == '"') { advance(); return true; }
      if (c < 0x20) return fail("control character in a string (escape it)");
      if (c != '\\') {
        out->push_back(static_cast<char>(c));
        advance();
        continue;
      }
      advance();
      if (at_end()) return fail("unterminated string");
      const char e = peek();
      advance();
      switch (e) {
        case '"': out->push_back('"'); break;
        case '\\': out->push_back('\\'); break;
        case '/': out->push_back('/'); break;
        case 'b': out->push_back('\b'); break;
        case 'f': out->push_back('\f'); break;
        case 'n': out->push_back('\n'); break;
        case 'r': out->push_back('\r'); break;
        case 't': out->push_back('\t'); break;
        case 'u': {
          uint32_t cp = 0;
          if (!parse_hex4(&cp)) return false;
          if (cp >= 0xD800 && cp < 0xDC00) {  // surrogate pair
            uint32_t low = 0;
            if (!literal("\\u") || !parse_hex4(&low) || low < 0xDC00 || low >= 0xE000) {
              return fail("unpaired UTF-16 surrogate in \\u escape");
            }
            cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
          } else if (cp >= 0xDC00 && cp < 0xE000) {
            return fail("unpaired UTF-16 surrogate in \\u escape");
          }
          append_utf8(cp, out);
          break;
        }
        default:
          return fail("unknown escape '\\" + shown(e) + "'");
      }
    }
  }

  bool parse_number(JsonValue* v) {
    const std::size_t start = i_;
    if (peek() == '-') advance();
    if (peek() == '0') {
      advance();
    } else if (peek() >= '1' && peek() <= '9') {
      while (peek() >= '0' && peek() <= '9') advance();
    } else {
      return fail("bad number");
    }
    if (peek() == '.') {
      advance();
      if (!(peek() >= '0' && peek() <= '9')) return fail("bad number (digit expected after '.')");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    if (peek() == 'e' || peek() == 'E') {
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (!(peek() >= '0' && peek() <= '9')) return fail("bad number (digit expected in exponent)");
      while (peek() >= '0' && peek() <= '9') advance();
    }
    v->type = JsonValue::Type::kNumber;
    v->number = std::strtod(s_.substr(start, i_ - start).c_str(), nullptr);
    return true;
  }

  const std::string& s_;
  const std::string& name_;
  std::string* error_ = nullptr;
  std::size_t i_ = 0;
  int line_ = 1;
  std::size_t line_start_ = 0;
};

}  // namespace

const JsonValue* JsonValue::find(const std::string& key) const {
  for (const auto& member : object) {
    if (member.first == key) return &member.second;
  }
  return nullptr;
}

std::string JsonValue::where() const {
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

const char* json_type_name(JsonValue::Type t) {
  switch (t) {
    case JsonValue::Type::kNull: return "null";
    case JsonValue::Type::kBool: return "a boolean";
    case JsonValue::Type::kNumber: return "a number";
    case JsonValue::Type::kString: return "a string";
    case JsonValue::Type::kArray: return "an array";
    case JsonValue::Type::kObject: return "an object";
  }
  return "?";
}

bool parse_json(const std::string& text, const std::string& name, JsonValue* out,
                std::string* error) {
  *out = JsonValue();
  return Parser(text, name).parse(out, error);
}

bool read_json_file(const std::string& path, JsonValue* out, std::string* error) {
  std::vector<uint8_t> bytes;
  if (!read_file(path, &bytes, error)) return false;
  return parse_json(std::string(bytes.begin(), bytes.end()), path, out, error);
}

std::string json_quote(const std::string& s) {
  std::string out = "\"";
  for (const char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out.push_back(ch);
        }
    }
  }
  return out + "\"";
}

void JsonWriter::separate() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (!first_.empty()) {
    if (!first_.back()) out_ += ", ";
    first_.back() = false;
  }
}

JsonWriter& JsonWriter::begin_object() {
  separate();
  out_ += '{';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_object() {
  out_ += '}';
  first_.pop_back();
  return *this;
}
JsonWriter& JsonWriter::begin_array() {
  separate();
  out_ += '[';
  first_.push_back(true);
  return *this;
}
JsonWriter& JsonWriter::end_array() {
  out_ += ']';
  first_.pop_back();
  return *this;
}
JsonWriter& JsonWriter::key(const char* k) {
  separate();
  out_ += json_quote(k);
  out_ += ": ";
  after_key_ = true;
  return *this;
}
JsonWriter& JsonWriter::value(const std::string& s) {
  separate();
  out_ += json_quote(s);
  return *this;
}
JsonWriter& JsonWriter::value(const char* s) { return value(std::string(s)); }
JsonWriter& JsonWriter::value(int64_t v) {
  separate();
  out_ += std::to_string(v);
  return *this;
}
JsonWriter& JsonWriter::value(float v) {
  separate();
  if (!std::isfinite(v)) {
    out_ += "null";
    return *this;
  }
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(v));
  out_ += buf;
  return *this;
}
JsonWriter& JsonWriter::value(bool v) {
  separate();
  out_ += v ? "true" : "false";
  return *this;
}
JsonWriter& JsonWriter::null() {
  separate();
  out_ += "null";
  return *this;
}
JsonWriter& JsonWriter::floats(const float* v, int n) {
  begin_array();
  for (int i = 0; i < n; ++i) value(v[i]);
  return end_array();
}

}  // namespace lwit_io
