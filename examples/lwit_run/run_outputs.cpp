#include "run_outputs.h"

#include <cstdio>

#include "episode.h"
#include "file_util.h"
#include "json.h"
#include "overlay.h"

namespace lwit_run {
namespace {

// One whole line per write().
bool write_line(lwit_io::OutputFile* f, const std::string& line, std::string* error) {
  const std::string whole = line + "\n";
  return f->write(whole.data(), whole.size(), error);
}

}  // namespace

bool RunOutputs::open(const std::string& out_dir, std::string* error) {
  dir_ = out_dir;
  if (dir_.empty()) return true;
  return lwit_io::make_dirs(dir_, error) &&
         trace_.open(lwit_io::join_path(dir_, "trace.jsonl"), error) &&
         detections_.open(lwit_io::join_path(dir_, "detections.jsonl"), error);
}

bool RunOutputs::write_detections(int frame, const lwit::ViewDetections* views, std::string* error) {
  if (!detections_.is_open()) return true;
  for (int k = 0; k < lwit::kK; ++k) {
    lwit_io::JsonWriter w;
    w.begin_object().key("frame").value(frame).key("view").value(lwit_io::kViewNames[k]);
    w.key("detections").begin_array();
    for (int n = 0; n < views[k].count; ++n) {
      w.begin_object().key("box").floats(views[k].boxes[n], 4);
      w.key("label").value(views[k].labels[n]).key("score").value(views[k].scores[n]).end_object();
    }
    w.end_array().end_object();
    if (!write_line(&detections_, w.str(), error)) return false;
  }
  return true;
}

bool RunOutputs::write_step(int frame, const lwit::AgentStepResult& r, const Names& names,
                            const lwit_io::Image* center, std::string* mask_png, std::string* error) {
  mask_png->clear();
  if (!trace_.is_open()) return true;
  const lwit::PolicyStepResult& p = *r.policy;
  for (int i = 0; i < p.timestep_count; ++i) {
    const lwit::PolicyTimestep& ts = p.timesteps[i];
    // The last timestep of a step carries the robot action and so the pictures.
    const bool pictures = i == p.timestep_count - 1 && r.has_object;
    std::string rel_mask;
    if (pictures) {
      char stem[64];
      std::snprintf(stem, sizeof(stem), "t%04d_frame%03d", ts.t, frame);
      char caption[160];
      std::snprintf(caption, sizeof(caption), "t=%d %s %s %.2f", ts.t, names.action(ts.action).c_str(),
                    names.label(r.object_label).c_str(), static_cast<double>(r.object_score));
      if (r.has_mask) {
        rel_mask = std::string(stem) + "_mask.png";
        if (!lwit_io::write_png(lwit_io::join_path(dir_, rel_mask),
                                lwit_io::mask_picture(r.mask, lwit::kW, lwit::kH), error)) {
          return false;
        }
      }
      if (center) {
        const lwit_io::Image overlay =
            lwit_io::overlay_picture(*center, r.has_mask ? r.mask : nullptr, r.object_box, caption);
        if (!lwit_io::write_png(lwit_io::join_path(dir_, std::string(stem) + "_overlay.png"),
                                overlay, error)) {
          return false;
        }
      }
      *mask_png = rel_mask;
    }
    lwit_io::JsonWriter w;
    w.begin_object().key("t").value(ts.t).key("frame").value(frame).key("instr").value(ts.instr);
    w.key("action").value(names.action(ts.action));
    w.key("p_action").floats(ts.p_action, lwit::kActions);
    w.key("p_instr_action").floats(ts.p_instr_action, lwit::kNA);
    w.key("p_instr_object").floats(ts.p_instr_object, lwit::kNO);
    w.key("view_gate").floats(ts.view_gate, lwit::kK);
    w.key("mask_det").value(ts.mask_det);
    w.key("p_mask").floats(ts.p_mask, ts.p_mask_count);
    w.key("mask_png");
    if (rel_mask.empty()) {
      w.null();
    } else {
      w.value(rel_mask);
    }
    w.end_object();
    if (!write_line(&trace_, w.str(), error)) return false;
  }
  return true;
}

bool RunOutputs::finish(bool complete, std::string* error) {
  for (lwit_io::OutputFile* f : {&trace_, &detections_}) {
    if (!f->is_open()) continue;
    if (complete) {
      if (!f->commit(error)) return false;
      continue;
    }
    if (!lwit_io::remove_file(f->path(), error) || !f->commit_as(f->path() + ".partial", error)) {
      return false;
    }
  }
  return true;
}

}  // namespace lwit_run
