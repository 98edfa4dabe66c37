// The JSON reader: a recursive-descent parser writing one node per value, in document order
// (a container's node is followed by its members' subtrees), into a JsonData.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <unordered_set>

#include "json.h"
#include "text.h"

namespace lwit_io {

// tag: bits 0-2 the type, bit 3 set when a string lives in the pool (it had escapes),
// bits 4-31 the value's byte offset in the text. Numbers keep their double in a, b;
// strings their offset and length; containers their count (a) and the index one past
// their subtree (b).
struct JsonNode {
  uint32_t tag;
  uint32_t a;
  uint32_t b;
};

struct JsonData {
  static constexpr std::size_t kMaxText = (std::size_t{1} << 28) - 1;  // offsets fit the tag
  std::string text;
  std::string pool;
  std::vector<JsonNode> nodes;

  const JsonNode& node(uint32_t i) const { return nodes[i]; }
  static JsonValue::Type type_of(const JsonNode& n) { return static_cast<JsonValue::Type>(n.tag & 7u); }
  static bool is_container(const JsonNode& n) {
    return type_of(n) == JsonValue::Type::kArray || type_of(n) == JsonValue::Type::kObject;
  }
  uint32_t end_of(uint32_t i) const { return is_container(nodes[i]) ? nodes[i].b : i + 1; }
  std::string_view str(uint32_t i) const {
    const JsonNode& n = nodes[i];
    const std::string& where = (n.tag & 8u) ? pool : text;
    return std::string_view(where.data() + n.a, n.b);
  }
};

namespace {

constexpr int kMaxDepth = 64;
constexpr std::size_t kLinearKeyCheck = 8;  // objects up to this size: compare keys directly

// Hashes and compares key nodes of one document by their text.
struct KeyHash {
  const JsonData* d;
  std::size_t operator()(uint32_t i) const { return std::hash<std::string_view>()(d->str(i)); }
};
struct KeyEqual {
  const JsonData* d;
  bool operator()(uint32_t x, uint32_t y) const { return d->str(x) == d->str(y); }
};
using KeySet = std::unordered_set<uint32_t, KeyHash, KeyEqual>;

// An upper bound of the node count: every value but the first follows one of [ { , :
// (outside strings), so that the nodes are allocated once, at their final size.
std::size_t count_nodes_bound(const std::string& s) {
  std::size_t n = 1;
  bool in_string = false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{' || c == ',' || c == ':') {
      ++n;
    }
  }
  return n;
}

class Parser {
 public:
  Parser(JsonData* d, const std::string& name) : d_(d), s_(d->text), name_(name) {}

  bool parse(std::string* error) {
    error_ = error;
    skip_space();
    if (!parse_value(0)) return false;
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
  uint32_t add(JsonValue::Type type, std::size_t pos) {
    d_->nodes.push_back({static_cast<uint32_t>(type) | static_cast<uint32_t>(pos << 4), 0, 0});
    return static_cast<uint32_t>(d_->nodes.size() - 1);
  }

  bool parse_value(int depth) {
    if (depth > kMaxDepth) return fail("nesting deeper than " + std::to_string(kMaxDepth));
    if (at_end()) return fail("unexpected end of input, expected a value");
    const std::size_t pos = i_;
    const char c = peek();
    if (c == '{') return parse_object(depth);
    if (c == '[') return parse_array(depth);
    if (c == '"') return parse_string(add(JsonValue::Type::kString, pos));
    if (c == '-' || (c >= '0' && c <= '9')) return parse_number(add(JsonValue::Type::kNumber, pos));
    if (literal("true")) { d_->nodes[add(JsonValue::Type::kBool, pos)].a = 1; return true; }
    if (literal("false")) { add(JsonValue::Type::kBool, pos); return true; }
    if (literal("null")) { add(JsonValue::Type::kNull, pos); return true; }
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7F) {
      return fail("unexpected byte " + escape_for_line(std::string(1, c)) + ", expected a value");
    }
    return fail(std::string("unexpected character '") + c + "', expected a value");
  }

  // Fails when the key node `key` repeats one of the object's earlier keys (`keys`: the
  // earlier key nodes while few, then `set`).
  bool check_duplicate(uint32_t key, std::vector<uint32_t>* keys, std::unique_ptr<KeySet>* set) {
    const std::string_view k = d_->str(key);
    bool duplicate = false;
    if (*set) {
      duplicate = !(*set)->insert(key).second;
    } else {
      for (const uint32_t other : *keys) duplicate = duplicate || d_->str(other) == k;
      keys->push_back(key);
      if (!duplicate && keys->size() > kLinearKeyCheck) {
        set->reset(new KeySet(keys->size() * 2, KeyHash{d_}, KeyEqual{d_}));
        (*set)->insert(keys->begin(), keys->end());
      }
    }
    if (duplicate) return fail("duplicate key " + quoted_key(k));
    return true;
  }
  static std::string quoted_key(std::string_view k) { return "\"" + escape_for_line(k) + "\""; }

  bool parse_object(int depth) {
    const uint32_t self = add(JsonValue::Type::kObject, i_);
    advance();  // {
    skip_space();
    uint32_t count = 0;
    std::vector<uint32_t> keys;
    std::unique_ptr<KeySet> set;
    if (peek() == '}') {
      advance();
    } else {
      while (true) {
        skip_space();
        if (peek() != '"') return fail("expected a string key in the object");
        const uint32_t key = add(JsonValue::Type::kString, i_);
        if (!parse_string(key) || !check_duplicate(key, &keys, &set)) return false;
        skip_space();
        if (peek() != ':') return fail("expected ':' after the key " + quoted_key(d_->str(key)));
        advance();
        skip_space();
        if (!parse_value(depth + 1)) return false;
        ++count;
        skip_space();
        if (peek() == ',') { advance(); continue; }
        if (peek() == '}') { advance(); break; }
        return fail("expected ',' or '}' in the object");
      }
    }
    d_->nodes[self].a = count;
    d_->nodes[self].b = static_cast<uint32_t>(d_->nodes.size());
    return true;
  }

  bool parse_array(int depth) {
    const uint32_t self = add(JsonValue::Type::kArray, i_);
    advance();  // [
    skip_space();
    uint32_t count = 0;
    if (peek() == ']') {
      advance();
    } else {
      while (true) {
        skip_space();
        if (!parse_value(depth + 1)) return false;
        ++count;
        skip_space();
        if (peek() == ',') { advance(); continue; }
        if (peek() == ']') { advance(); break; }
        return fail("expected ',' or ']' in the array");
      }
    }
    d_->nodes[self].a = count;
    d_->nodes[self].b = static_cast<uint32_t>(d_->nodes.size());
    return true;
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

  bool parse_escape(std::string* out) {
    const std::size_t start = i_;
    advance();  // backslash
    if (at_end()) return fail("unterminated string");
    const char e = peek();
    advance();
    switch (e) {
      case '"': out->push_back('"'); return true;
      case '\\': out->push_back('\\'); return true;
      case '/': out->push_back('/'); return true;
      case 'b': out->push_back('\b'); return true;
      case 'f': out->push_back('\f'); return true;
      case 'n': out->push_back('\n'); return true;
      case 'r': out->push_back('\r'); return true;
      case 't': out->push_back('\t'); return true;
      case 'u': break;
      default:
        return fail("unknown escape '\\" + escape_for_line(std::string(1, e)) + "'");
    }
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
    if (cp == 0) {
      i_ = start;  // no newline inside a string: the column is right
      return fail("\\u0000 (NUL) in a string");
    }
    append_utf8(cp, out);
    return true;
  }

  // The string at i_ into node n: kept in place when it has no escapes, else decoded into
  // the pool.
  bool parse_string(uint32_t n) {
    advance();  // opening quote
    const std::size_t start = i_;
    std::string decoded;
    bool escaped = false;
    while (true) {
      if (at_end()) return fail("unterminated string");
      const unsigned char c = static_cast<unsigned char>(s_[i_]);
      if (c == '"') break;
      if (c < 0x20) return fail("control character in a string (escape it)");
      if (c == '\\') {
        if (!escaped) decoded.assign(s_, start, i_ - start);
        escaped = true;
        if (!parse_escape(&decoded)) return false;
        continue;
      }
      std::size_t len = 1;
      if (c >= 0x80) {
        len = utf8_sequence_length(reinterpret_cast<const unsigned char*>(s_.data()) + i_, s_.size() - i_);
        if (len == 0) return fail("invalid UTF-8 in a string");
      }
      if (escaped) decoded.append(s_, i_, len);
      i_ += len;  // no newline inside a string: the line count is unchanged
    }
    JsonNode& node = d_->nodes[n];
    if (escaped) {
      node.tag |= 8u;
      node.a = static_cast<uint32_t>(d_->pool.size());
      node.b = static_cast<uint32_t>(decoded.size());
      d_->pool += decoded;
    } else {
      node.a = static_cast<uint32_t>(start);
      node.b = static_cast<uint32_t>(i_ - start);
    }
    advance();  // closing quote
    return true;
  }

  // The value of the number token at s_[start, start + len): integers of up to 15 digits
  // exactly, directly; the others with strtod on a NUL-terminated copy of the token.
  double number_value(std::size_t start, std::size_t len) const {
    const char* t = s_.data() + start;
    const bool negative = t[0] == '-';
    if (len - negative <= 15) {
      double v = 0;
      std::size_t k = negative;
      for (; k < len && t[k] >= '0' && t[k] <= '9'; ++k) v = v * 10 + (t[k] - '0');
      if (k == len) return negative ? -v : v;
    }
    char small[64];
    std::string big;
    const char* z = small;
    if (len < sizeof(small)) {
      std::memcpy(small, t, len);
      small[len] = '\0';
    } else {
      big.assign(t, len);
      z = big.c_str();
    }
    return std::strtod(z, nullptr);
  }

  bool parse_number(uint32_t n) {
    const std::size_t start = i_;
    auto digit = [&] { return peek() >= '0' && peek() <= '9'; };
    if (peek() == '-') advance();
    if (peek() == '0') {
      advance();
    } else if (peek() >= '1' && peek() <= '9') {
      while (digit()) advance();
    } else {
      return fail("bad number");
    }
    if (peek() == '.') {
      advance();
      if (!digit()) return fail("bad number (digit expected after '.')");
      while (digit()) advance();
    }
    if (peek() == 'e' || peek() == 'E') {
      advance();
      if (peek() == '+' || peek() == '-') advance();
      if (!digit()) return fail("bad number (digit expected in exponent)");
      while (digit()) advance();
    }
    const double v = number_value(start, i_ - start);
    if (!std::isfinite(v)) {
      const std::string token(s_, start, std::min<std::size_t>(i_ - start, 40));
      i_ = start;
      return fail("number out of range: " + token);
    }
    std::memcpy(&d_->nodes[n].a, &v, sizeof(v) / 2);
    std::memcpy(&d_->nodes[n].b, reinterpret_cast<const char*>(&v) + sizeof(v) / 2, sizeof(v) / 2);
    return true;
  }

  JsonData* d_;
  const std::string& s_;
  const std::string& name_;
  std::string* error_ = nullptr;
  std::size_t i_ = 0;
  int line_ = 1;
  std::size_t line_start_ = 0;
};

}  // namespace

JsonValue::Type JsonValue::type() const {
  return doc_ ? JsonData::type_of(doc_->node(index_)) : Type::kNull;
}

bool JsonValue::boolean() const { return type() == Type::kBool && doc_->node(index_).a != 0; }

double JsonValue::number() const {
  if (type() != Type::kNumber) return 0;
  const JsonNode& n = doc_->node(index_);
  double v;
  std::memcpy(&v, &n.a, sizeof(v) / 2);
  std::memcpy(reinterpret_cast<char*>(&v) + sizeof(v) / 2, &n.b, sizeof(v) / 2);
  return v;
}

std::string_view JsonValue::str() const {
  return type() == Type::kString ? doc_->str(index_) : std::string_view();
}

std::size_t JsonValue::size() const {
  return is_array() || is_object() ? doc_->node(index_).a : 0;
}

uint32_t JsonValue::end_index() const { return doc_->end_of(index_); }

JsonValue::Elements JsonValue::elements() const {
  if (!is_array()) return Elements(doc_, 0, 0);
  return Elements(doc_, index_ + 1, end_index());
}

JsonValue::Members JsonValue::members() const {
  if (!is_object()) return Members(doc_, 0, 0);
  return Members(doc_, index_ + 1, end_index());
}

template <>
JsonValue JsonRange<JsonValue>::item(const JsonData* doc, uint32_t index) {
  return JsonValue(doc, index);
}
template <>
uint32_t JsonRange<JsonValue>::next(const JsonData* doc, uint32_t index) {
  return doc->end_of(index);
}
template <>
JsonMember JsonRange<JsonMember>::item(const JsonData* doc, uint32_t index) {
  return {JsonValue(doc, index), JsonValue(doc, index + 1)};  // key, value
}
template <>
uint32_t JsonRange<JsonMember>::next(const JsonData* doc, uint32_t index) {
  return doc->end_of(index + 1);
}

JsonValue JsonValue::at(std::size_t i) const {
  if (i >= size() || !is_array()) return JsonValue();
  uint32_t k = index_ + 1;
  for (std::size_t j = 0; j < i; ++j) k = doc_->end_of(k);
  return JsonValue(doc_, k);
}

JsonValue JsonValue::find(std::string_view key) const {
  for (const JsonMember& m : members()) {
    if (m.name() == key) return m.value;
  }
  return JsonValue();
}

int JsonValue::line() const {
  if (!doc_) return 0;
  const std::size_t pos = doc_->node(index_).tag >> 4;
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i) line += doc_->text[i] == '\n';
  return line;
}

int JsonValue::column() const {
  if (!doc_) return 0;
  const std::size_t pos = doc_->node(index_).tag >> 4;
  const std::size_t nl = pos == 0 ? std::string::npos : doc_->text.rfind('\n', pos - 1);
  return static_cast<int>(nl == std::string::npos ? pos + 1 : pos - nl);
}

std::string JsonValue::where() const {
  return "line " + std::to_string(line()) + ", column " + std::to_string(column());
}

JsonDocument::JsonDocument() = default;
JsonDocument::~JsonDocument() = default;
JsonDocument::JsonDocument(JsonDocument&&) noexcept = default;
JsonDocument& JsonDocument::operator=(JsonDocument&&) noexcept = default;

JsonValue JsonDocument::root() const {
  return data_ && !data_->nodes.empty() ? JsonValue(data_.get(), 0) : JsonValue();
}

std::size_t json_memory_bytes(const JsonDocument& doc) {
  const JsonData* d = doc.data_.get();
  if (!d) return 0;
  return sizeof(JsonData) + d->text.capacity() + d->pool.capacity() +
         d->nodes.capacity() * sizeof(JsonNode);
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

bool parse_json(std::string text, const std::string& name, JsonDocument* out, std::string* error) {
  out->data_.reset();
  if (text.size() > JsonData::kMaxText) {
    *error = name + ": " + std::to_string(text.size()) + " bytes, more than the reader's " +
             std::to_string(JsonData::kMaxText) + "-byte limit";
    return false;
  }
  std::unique_ptr<JsonData> d(new JsonData);
  d->text = std::move(text);
  d->nodes.reserve(count_nodes_bound(d->text));
  if (!Parser(d.get(), name).parse(error)) return false;
  out->data_ = std::move(d);
  return true;
}

bool read_json_file(const std::string& path, JsonDocument* out, std::string* error,
                    const ReadLimit& limit) {
  std::string text;
  if (!read_text_file(path, &text, error, limit)) return false;
  return parse_json(std::move(text), path, out, error);
}

}  // namespace lwit_io
