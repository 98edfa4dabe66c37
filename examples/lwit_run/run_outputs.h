// What lwit-run writes to OUT_DIR (SPEC section 6): trace.jsonl (one object per policy
// timestep), detections.jsonl (one object per frame and view), and per manipulation a
// mask PNG and an overlay PNG of the center view.
//
// Every write is checked. The PNGs are written whole under a temporary name and renamed;
// the two .jsonl files are written one whole line per write() under temporary names, and
// renamed by finish(): to trace.jsonl and detections.jsonl when the run completed, else to
// trace.jsonl.partial and detections.jsonl.partial (the lines of the frames that ran; a
// trace.jsonl left by an earlier run is removed, as it would not match the new pictures).
// An existing symbolic link at an output path is refused, never followed.
#pragma once

#include <string>

#include "file_util.h"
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
  // out_dir empty: nothing is written (stdout only).
  bool open(const std::string& out_dir, std::string* error);

  // Writes the frame's detections (kK lines) the first time a frame is used.
  bool write_detections(int frame, const lwit::ViewDetections* views, std::string* error);

  // Writes the step's trace records and, for a manipulation, its pictures. center may be
  // null (no center image: the overlay is skipped). Sets *mask_png (relative to OUT_DIR)
  // to the mask picture's path, or empty.
  bool write_step(int frame, const lwit::AgentStepResult& r, const Names& names,
                  const lwit_io::Image* center, std::string* mask_png, std::string* error);

  // Renames the .jsonl files into place (see above): complete = the run ended normally.
  bool finish(bool complete, std::string* error);
  bool enabled() const { return !dir_.empty(); }

 private:
  std::string dir_;
  lwit_io::OutputFile trace_;
  lwit_io::OutputFile detections_;
};

}  // namespace lwit_run
