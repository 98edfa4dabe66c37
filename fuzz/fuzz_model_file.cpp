// The weight-file reader: ModelFile::open on arbitrary bytes (with and without the data
// checksums), then what the agent binds from an opened file: the detector and the policy.
// Oracles besides the sanitizers: a refusal has a one-line message and leaves an already
// opened ModelFile exactly as it was.
#include <cstring>
#include <vector>

#include "detector/detector.h"
#include "fuzz_util.h"
#include "lwit/model_file.h"
#include "lwit/policy.h"
#include "status_check.h"

namespace {

// A valid file opened once: the "state before" of every refused open.
struct Baseline {
  std::vector<uint8_t> bytes;
  lwit::ModelFile model;
};

const Baseline& baseline() {
  static Baseline* b = [] {
    auto* out = new Baseline;
    std::size_t size = 0;
    const void* p = lwit_fuzz::map_file(lwit_fuzz::fixtures_dir() + "/weights/small.lwt", &size);
    out->bytes.assign(static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + size);
    const lwit::Status s = out->model.open(p, size);
    if (!s.ok()) lwit_fuzz::die(std::string("weights/small.lwt does not open: ") + s.message);
    return out;
  }();
  return *b;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const Baseline& base = baseline();
  // The format needs 64-byte alignment (an mmap gives it): copy into an exact-size buffer
  // so that ASan sees any read past the end.
  uint8_t* file = static_cast<uint8_t*>(aligned_alloc(64, (size + 63) / 64 * 64 + 64));
  if (size) std::memcpy(file, data, size);
  for (bool verify : {true, false}) {
    // Byte copy (padding included), so that the comparison below is byte-exact.
    lwit::ModelFile model;
    std::memcpy(static_cast<void*>(&model), &base.model, sizeof(model));
    lwit::OpenOptions options;
    options.verify_data_checksums = verify;
    const lwit::Status s = model.open(file, size, options);
    lwit_fuzz::check_status(s, "ModelFile::open");
    if (!s.ok()) {
      lwit_fuzz::check(std::memcmp(&model, &base.model, sizeof(model)) == 0,
                       "a refused ModelFile::open changed the ModelFile");
      continue;
    }
    // Everything the reader exposes must be inside the file.
    for (uint32_t i = 0; i < model.tensor_count(); ++i) {
      const lwit::TensorView t = model.tensor(i);
      lwit_fuzz::check_inside(t.data, t.bytes, file, size, "tensor data");
      lwit_fuzz::check_inside(t.name, std::strlen(t.name) + 1, file, size, "tensor name");
    }
    const lwit::StringList* lists[] = {&model.class_names(), &model.action_names(),
                                       &model.view_names(), &model.vocab()};
    for (const lwit::StringList* l : lists) {
      for (uint32_t i = 0; i < l->count; ++i) {
        lwit_fuzz::check_inside(l->str(i), l->len(i), file, size, "string list entry");
        (void)model.vocab_index(l->str(i), l->len(i));
      }
    }
    static lwit::DetectorWeights detector;
    lwit_fuzz::check_status(lwit::bind_detector(model, &detector), "bind_detector");
    static uint8_t tables[lwit::kPolicyTablesBytes];
    lwit::Policy policy;
    const lwit::Status p = policy.bind(model, tables, sizeof(tables));
    lwit_fuzz::check_status(p, "Policy::bind");
    lwit_fuzz::check(p.ok() == policy.bound(), "Policy::bind: status and bound() disagree");
  }
  free(file);
  return 0;
}
