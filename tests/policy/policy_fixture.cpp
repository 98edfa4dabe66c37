#include "policy_fixture.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "doctest/doctest.h"
#include "npy.h"

namespace policy_test {

std::string fixtures_dir() { return std::string(LWIT_FIXTURES_DIR) + "/policy"; }

std::unique_ptr<LoadedModel> load_model(const std::string& name) {
  auto m = std::make_unique<LoadedModel>();
  std::string error;
  const std::string path = fixtures_dir() + "/" + name;
  REQUIRE_MESSAGE(m->file.open(path, &error), error);
  const lwit::Status st = m->model.open(m->file.data(), m->file.size());
  REQUIRE_MESSAGE(st.ok(), path << ": " << st.message);
  return m;
}

namespace {

lwit_io::NpyArray npy(const std::string& path) {
  lwit_io::NpyArray a;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_npy(path, &a, &error), error);
  return a;
}

void fill_view(const std::string& prefix, lwit::ViewDetections* v) {
  const lwit_io::NpyArray f = npy(prefix + ".features.npy"), s = npy(prefix + ".scores.npy"),
                          l = npy(prefix + ".labels.npy"), b = npy(prefix + ".boxes.npy");
  const int n = static_cast<int>(s.numel());
  REQUIRE(n <= lwit::kN);
  REQUIRE(f.numel() == int64_t(n) * lwit::kF);
  REQUIRE(b.numel() == int64_t(n) * 4);
  REQUIRE(l.dtype == lwit_io::NpyDType::kI64);
  std::memset(static_cast<void*>(v), 0, sizeof(*v));
  v->count = n;
  if (n == 0) return;
  std::memcpy(v->features, f.f32(), sizeof(float) * n * lwit::kF);
  std::memcpy(v->scores, s.f32(), sizeof(float) * n);
  std::memcpy(v->boxes, b.f32(), sizeof(float) * n * 4);
  for (int i = 0; i < n; ++i) {
    v->labels[i] = static_cast<int32_t>(l.i64()[i]);
    v->proposal[i] = -1;
  }
}

}  // namespace

Episode load_episode(const std::string& name) {
  Episode e;
  const std::string dir = fixtures_dir() + "/episodes/" + name;
  lwit_io::JsonDocument doc;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_json_file(dir + "/episode.json", &doc, &error), error);
  const lwit_io::JsonValue ep = doc.root();
  REQUIRE_MESSAGE(lwit_io::read_json_file(dir + "/summary.json", &e.summary, &error), error);
  e.goal = ep.find("goal").string();
  for (lwit_io::JsonValue s : ep.find("instructions").elements()) e.instructions.push_back(s.string());
  for (const auto& s : e.instructions) e.instruction_ptrs.push_back(s.c_str());
  static const char* kViews[lwit::kK] = {"center", "left", "right", "up", "down"};
  for (lwit_io::JsonValue frame : ep.find("frames").elements()) {
    std::unique_ptr<lwit::ViewDetections[]> views(new lwit::ViewDetections[lwit::kK]);
    const lwit_io::JsonValue det = frame.find("detections");
    REQUIRE(det.is_object());
    for (int k = 0; k < lwit::kK; ++k) fill_view(dir + "/" + det.find(kViews[k]).string(), &views[k]);
    e.frames.push_back(std::move(views));
  }
  e.reference = read_jsonl(dir + "/reference.jsonl");
  return e;
}

std::vector<lwit_io::JsonDocument> read_jsonl(const std::string& path) {
  std::vector<lwit_io::JsonDocument> out;
  std::ifstream in(path);
  std::string line, error;
  while (std::getline(in, line)) {
    lwit_io::JsonDocument rec;
    REQUIRE_MESSAGE(lwit_io::parse_json(line, path, &rec, &error), error);
    out.push_back(std::move(rec));
  }
  REQUIRE_MESSAGE(!out.empty(), path << ": no records");
  return out;
}

std::vector<float> floats(const lwit_io::JsonValue& array) {
  std::vector<float> out;
  for (lwit_io::JsonValue v : array.elements()) out.push_back(static_cast<float>(v.number()));
  return out;
}

std::vector<uint8_t>& workspace() {
  static std::vector<uint8_t> ws(lwit::kPolicyWorkspaceBytes);
  return ws;
}

std::vector<uint8_t>& tables_memory() {
  static std::vector<uint8_t> tables(lwit::kPolicyTablesBytes);
  return tables;
}

}  // namespace policy_test
