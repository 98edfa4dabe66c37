// A small JSON reader (for episode.json and the test fixtures) and writer (for trace.jsonl,
// detections.jsonl).
//
// The reader is a strict RFC 8259 parser: UTF-8 only (invalid UTF-8 is refused), no
// duplicate keys, no "\u0000" in strings (a NUL would silently cut the text short), numbers
// within the range of a double, nesting at most 64 deep; errors give line and column.
// A parsed document is compact: one 12-byte node per value, strings without escapes kept in
// place in the text, so memory is a small constant factor of the text's size (at most about
// 7x, for a text of nothing but one-digit numbers), and the duplicate-key check is linear.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "file_util.h"

namespace lwit_io {

struct JsonData;  // the nodes and the text of a document
struct JsonMember;
template <typename Item>
class JsonRange;  // an array's elements or an object's members

// A view of one value of a JsonDocument; valid while the document lives. A default or
// "not found" value is invalid (valid() is false, its type is kNull).
class JsonValue {
 public:
  enum class Type : uint8_t { kNull, kBool, kNumber, kString, kArray, kObject };

  JsonValue() = default;
  bool valid() const { return doc_ != nullptr; }
  explicit operator bool() const { return valid(); }

  Type type() const;
  bool is_null() const { return type() == Type::kNull; }
  bool is_bool() const { return type() == Type::kBool; }
  bool is_number() const { return type() == Type::kNumber; }
  bool is_string() const { return valid() && type() == Type::kString; }
  bool is_array() const { return valid() && type() == Type::kArray; }
  bool is_object() const { return valid() && type() == Type::kObject; }

  bool boolean() const;       // false unless a boolean
  double number() const;      // 0 unless a number
  std::string_view str() const;  // UTF-8 (no NUL); empty unless a string
  std::string string() const { return std::string(str()); }

  // Elements of an array or members of an object (0 otherwise).
  std::size_t size() const;
  // The i-th element of an array (invalid when out of range); walks i siblings.
  JsonValue at(std::size_t i) const;
  // Member of an object by key (invalid when missing).
  JsonValue find(std::string_view key) const;

  // Iteration over an array's elements (for (JsonValue e : v.elements())) or an object's
  // members in file order (for (const JsonMember& m : v.members())).
  using Elements = JsonRange<JsonValue>;
  using Members = JsonRange<JsonMember>;
  Elements elements() const;
  Members members() const;

  // Where the value starts, 1-based; "line 3, column 7", for messages.
  int line() const;
  int column() const;
  std::string where() const;

 private:
  friend struct JsonData;
  friend class JsonDocument;
  template <typename Item>
  friend class JsonRange;
  JsonValue(const JsonData* doc, uint32_t index) : doc_(doc), index_(index) {}
  uint32_t end_index() const;
  const JsonData* doc_ = nullptr;
  uint32_t index_ = 0;
};

struct JsonMember {
  JsonValue key;  // a string
  JsonValue value;
  std::string_view name() const { return key.str(); }
};

// The items of an array (JsonValue) or an object (JsonMember) in file order: the document's
// nodes [first, end), one item at a time.
template <typename Item>
class JsonRange {
 public:
  class Iterator {
   public:
    Item operator*() const { return JsonRange::item(doc_, index_); }
    Iterator& operator++() {
      index_ = JsonRange::next(doc_, index_);
      return *this;
    }
    bool operator!=(const Iterator& o) const { return index_ != o.index_; }
   private:
    friend class JsonRange;
    Iterator(const JsonData* doc, uint32_t index) : doc_(doc), index_(index) {}
    const JsonData* doc_;
    uint32_t index_;
  };
  Iterator begin() const { return Iterator(doc_, first_); }
  Iterator end() const { return Iterator(doc_, end_); }
 private:
  friend class JsonValue;
  JsonRange(const JsonData* doc, uint32_t first, uint32_t end) : doc_(doc), first_(first), end_(end) {}
  static Item item(const JsonData* doc, uint32_t index);     // the item at node `index`
  static uint32_t next(const JsonData* doc, uint32_t index);  // the node after it
  const JsonData* doc_;
  uint32_t first_, end_;
};
template <>
JsonValue JsonRange<JsonValue>::item(const JsonData* doc, uint32_t index);
template <>
uint32_t JsonRange<JsonValue>::next(const JsonData* doc, uint32_t index);
template <>
JsonMember JsonRange<JsonMember>::item(const JsonData* doc, uint32_t index);
template <>
uint32_t JsonRange<JsonMember>::next(const JsonData* doc, uint32_t index);

// A parsed JSON text. Movable; values stay valid when it moves.
class JsonDocument {
 public:
  JsonDocument();
  ~JsonDocument();
  JsonDocument(JsonDocument&&) noexcept;
  JsonDocument& operator=(JsonDocument&&) noexcept;
  JsonValue root() const;  // invalid when nothing was parsed

 private:
  friend std::size_t json_memory_bytes(const JsonDocument& doc);
  friend bool parse_json(std::string text, const std::string& name, JsonDocument* out,
                         std::string* error);
  std::unique_ptr<JsonData> data_;
};

const char* json_type_name(JsonValue::Type t);

// Bytes a parsed document holds (its text, decoded strings and nodes), for tests.
std::size_t json_memory_bytes(const JsonDocument& doc);

// Parses text; on failure returns false with "<name>:<line>:<column>: <reason>" (one line).
bool parse_json(std::string text, const std::string& name, JsonDocument* out, std::string* error);
// Reads (a regular file, at most limit) and parses a file.
bool read_json_file(const std::string& path, JsonDocument* out, std::string* error,
                    const ReadLimit& limit = kAnyFileLimit);

// Builds one JSON text (e.g. one line of a .jsonl file). Commas are inserted automatically;
// floats are printed with %.9g (round-trips every float32), non-finite floats as null.
class JsonWriter {
 public:
  JsonWriter& begin_object();
  JsonWriter& end_object();
  JsonWriter& begin_array();
  JsonWriter& end_array();
  JsonWriter& key(const char* k);
  JsonWriter& value(const std::string& s);
  JsonWriter& value(const char* s);
  JsonWriter& value(int64_t v);
  JsonWriter& value(int v) { return value(static_cast<int64_t>(v)); }
  JsonWriter& value(float v);
  JsonWriter& value(bool v);
  JsonWriter& null();
  JsonWriter& floats(const float* v, int n);  // an array of n floats

  const std::string& str() const { return out_; }

 private:
  void separate();
  std::string out_;
  std::vector<bool> first_;  // per open container: nothing written in it yet
  bool after_key_ = false;
};

// JSON string literal of s (quotes included, control characters escaped).
std::string json_quote(const std::string& s);

}  // namespace lwit_io
