// Test helpers: the policy fixtures of converters/lwit/fixtures_policy.py (see the README.md
// it writes), loaded with lwit_io. Tests may allocate; the runtime under test may not.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "json.h"
#include "lwit/detections.h"
#include "lwit/model_file.h"
#include "lwit/policy.h"
#include "mapped_file.h"

namespace policy_test {

std::string fixtures_dir();  // ${LWIT_FIXTURES_DIR}/policy

// A mapped and opened weight file; aborts the test on failure.
struct LoadedModel {
  lwit_io::MappedFile file;
  lwit::ModelFile model;
};
std::unique_ptr<LoadedModel> load_model(const std::string& name);

struct Episode {
  std::string goal;
  std::vector<std::string> instructions;
  std::vector<const char*> instruction_ptrs;
  // frames[f][k]: the K views of frame f.
  std::vector<std::unique_ptr<lwit::ViewDetections[]>> frames;
  std::vector<lwit_io::JsonDocument> reference;  // one per policy timestep
  lwit_io::JsonDocument summary;
};
Episode load_episode(const std::string& name);

std::vector<float> floats(const lwit_io::JsonValue& array);

// One JSON document per line of a file (at least one).
std::vector<lwit_io::JsonDocument> read_jsonl(const std::string& path);

// A policy workspace of exactly kPolicyWorkspaceBytes (shared by a test program).
std::vector<uint8_t>& workspace();
// Tables memory of exactly kPolicyTablesBytes for Policy::bind (shared by a test program:
// one bound Policy at a time).
std::vector<uint8_t>& tables_memory();

}  // namespace policy_test
