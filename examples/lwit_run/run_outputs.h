// What lwit-run writes to OUT_DIR (SPEC section 6): trace.jsonl (one object per policy
// timestep), detections.jsonl (one object per frame and view), and per manipulation a
// mask PNG and an overlay PNG of the center view.
#pragma once

#include <cstdio>
#include <string>

#include "image_io.h"
#include "lwit/agent.h"
#include "lwit/model_file.h"

namespace lwit_run {

// Names of the model's actions and classes (Agent::action_name / object_name), for output.
struct Names {
  const lwit::Agent* agent = nullptr;
  std::string action(int i) const { return agent->action_name(i); }
  std::string label(int i) const { return agent->object_name(i); }
};

class RunOutputs {
 public:
  ~RunOutputs();
  // out_dir empty: nothing is written (stdout only).
  bool open(const std::string& out_dir, std::string* error);

  // Writes the frame's detections (kK lines) the first time a frame is used.
  bool write_detections(int frame, const lwit::ViewDetections* views, std::string* error);

  // Writes the step's trace records and, for a manipulation, its pictures. center may be
  // null (no center image: the overlay is skipped). Sets *mask_png (relative to OUT_DIR)
  // to the mask picture's path, or empty.
  bool write_step(int frame, const lwit::AgentStepResult& r, const Names& names,
                  const lwit_io::Image* center, std::string* mask_png, std::string* error);

  bool close(std::string* error);
  bool enabled() const { return !dir_.empty(); }

 private:
  std::string dir_;
  FILE* trace_ = nullptr;
  FILE* detections_ = nullptr;
};

}  // namespace lwit_run
