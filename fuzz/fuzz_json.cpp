// The JSON reader of lwit_io (examples/common/json.*): parse_json on arbitrary text, then
// the writer on what was read (a parsed document written out must parse again to the same
// structure) and json_quote on every string.
#include <cfloat>
#include <cmath>
#include <string>

#include "json.h"
#include "status_check.h"

namespace {

// Writes v with JsonWriter (numbers as floats: the writer's number type).
void write(lwit_io::JsonValue v, lwit_io::JsonWriter* w) {
  using T = lwit_io::JsonValue::Type;
  switch (v.type()) {
    case T::kNull: w->null(); break;
    case T::kBool: w->value(v.boolean()); break;
    case T::kNumber:
      // Outside float's range the writer's input would be infinite: it writes null then.
      if (std::fabs(v.number()) <= FLT_MAX) {
        w->value(static_cast<float>(v.number()));
      } else {
        w->null();
      }
      break;
    case T::kString: w->value(v.string()); break;
    case T::kArray:
      w->begin_array();
      for (lwit_io::JsonValue e : v.elements()) write(e, w);
      w->end_array();
      break;
    case T::kObject:
      w->begin_object();
      for (const lwit_io::JsonMember& m : v.members()) {
        w->key(m.key.string().c_str());
        write(m.value, w);
      }
      w->end_object();
      break;
  }
}

// Same types, sizes, strings and keys (numbers are narrowed to float by the writer).
bool same_shape(lwit_io::JsonValue a, lwit_io::JsonValue b) {
  using T = lwit_io::JsonValue::Type;
  if (a.type() != b.type() && !(a.type() == T::kNumber && b.type() == T::kNull)) return false;
  if (a.type() == T::kString) return a.str() == b.str();
  if (a.type() == T::kBool) return a.boolean() == b.boolean();
  if (a.size() != b.size()) return false;
  if (a.is_array()) {
    auto j = b.elements().begin();
    for (lwit_io::JsonValue e : a.elements()) {
      if (!same_shape(e, *j)) return false;
      ++j;
    }
  }
  if (a.is_object()) {
    auto j = b.members().begin();
    for (const lwit_io::JsonMember& m : a.members()) {
      const lwit_io::JsonMember other = *j;
      if (m.name() != other.name() || !same_shape(m.value, other.value)) return false;
      ++j;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  lwit_io::JsonDocument doc;
  std::string error;
  if (!lwit_io::parse_json(text, "fuzz.json", &doc, &error)) {
    lwit_fuzz::check(!error.empty() && error.find('\n') == std::string::npos,
                     "parse_json: a refusal's message is empty or not one line");
    return 0;
  }
  lwit_io::JsonWriter w;
  write(doc.root(), &w);
  lwit_io::JsonDocument again;
  std::string error2;
  lwit_fuzz::check(lwit_io::parse_json(w.str(), "rewritten.json", &again, &error2),
                   "parse_json refused what JsonWriter wrote from a parsed document");
  lwit_fuzz::check(same_shape(doc.root(), again.root()),
                   "a parsed document written and parsed again differs");
  (void)lwit_io::json_quote(text);
  return 0;
}
