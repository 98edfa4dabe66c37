#include "episode.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string_view>

#include "file_util.h"
#include "json.h"
#include "npy.h"
#include "text.h"

namespace lwit_io {

const char* const kViewNames[lwit::kK] = {"center", "left", "right", "up", "down"};

namespace {

int view_index(std::string_view name) {
  for (int k = 0; k < lwit::kK; ++k) {
    if (name == kViewNames[k]) return k;
  }
  return -1;
}

bool file_exists(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0;
}

// SPEC section 6: paths are relative to the episode directory. Refuses an empty or absolute
// path, any ".." component (which could leave the directory) and control characters (a
// newline in a path would break every message that names the file; the JSON reader already
// refuses NUL).
bool check_relative_path(std::string_view path, const std::string& what, const std::string& file,
                         std::string* error) {
  const char* why = nullptr;
  if (path.empty()) why = "is an empty path";
  else if (path[0] == '/') why = "is an absolute path (paths are relative to the episode directory)";
  for (const char c : path) {
    if (!why && (static_cast<unsigned char>(c) < 0x20 || c == 0x7F)) why = "holds a control character";
  }
  std::size_t start = 0;
  while (!why && start <= path.size()) {
    const std::size_t end = std::min(path.find('/', start), path.size());
    if (path.substr(start, end - start) == "..") {
      why = "has a '..' component (paths stay inside the episode directory)";
    }
    start = end + 1;
  }
  if (!why) return true;
  *error = file + ": " + what + " " + quoted(path) + " " + why;
  return false;
}

// A member of `obj` that must be a string; `what` names it in messages.
bool get_string(const JsonValue& v, const std::string& what, const std::string& file,
                std::string* out, std::string* error) {
  if (!v.is_string()) {
    *error = file + ": " + what + " must be a string, found " + json_type_name(v.type()) + " at " +
             v.where();
    return false;
  }
  *out = v.string();
  return true;
}

bool parse_frame(const JsonValue& f, int index, const std::string& dir, const std::string& file,
                 EpisodeFrame* out, std::string* error) {
  const std::string what = "frames[" + std::to_string(index) + "]";
  if (!f.is_object()) {
    *error = file + ": " + what + " must be an object, found " + json_type_name(f.type()) + " at " +
             f.where();
    return false;
  }
  for (const JsonMember& member : f.members()) {
    const std::string_view key = member.name();
    const JsonValue v = member.value;
    if (key == "expert_action") {
      if (!get_string(v, what + ".expert_action", file, &out->expert_action, error)) return false;
    } else if (key == "detections") {
      if (!v.is_object()) {
        *error = file + ": " + what + ".detections must be an object {view: prefix}, found " +
                 json_type_name(v.type()) + " at " + v.where();
        return false;
      }
      out->has_detections = true;
      for (const JsonMember& view : v.members()) {
        const int k = view_index(view.name());
        if (k < 0) {
          *error = file + ": " + what + ".detections: unknown view name " + quoted(view.name()) +
                   " (views are center, left, right, up, down)";
          return false;
        }
        const std::string field = what + ".detections." + kViewNames[k];
        std::string prefix;
        if (!get_string(view.value, field, file, &prefix, error) ||
            !check_relative_path(prefix, field, file, error)) {
          return false;
        }
        out->detections[k] = join_path(dir, prefix);
      }
    } else {
      const int k = view_index(key);
      if (k < 0) {
        *error = file + ": " + what + ": unknown view name " + quoted(key) +
                 " (expected center, left, right, up, down, expert_action or detections)";
        return false;
      }
      const std::string field = what + "." + kViewNames[k];
      std::string path;
      if (!get_string(v, field, file, &path, error) ||
          !check_relative_path(path, field, file, error)) {
        return false;
      }
      out->image[k] = join_path(dir, path);
    }
  }
  for (int k = 0; k < lwit::kK; ++k) {
    if (out->has_detections && out->detections[k].empty()) {
      *error = file + ": " + what + ".detections lacks the view '" + kViewNames[k] + "'";
      return false;
    }
    if (!out->has_detections && out->image[k].empty()) {
      *error = file + ": " + what + " lacks the view '" + kViewNames[k] + "'";
      return false;
    }
  }
  return true;
}

// Loads prefix + suffix; checks dtype and shape (a -1 in want matches any size).
bool load_part(const std::string& prefix, const char* suffix, std::vector<int64_t> want,
               NpyArray* out, std::string* error) {
  const std::string path = prefix + suffix;
  if (!read_npy(path, out, error, kNpyLimit)) return false;
  bool ok = out->shape.size() == want.size();
  for (std::size_t i = 0; ok && i < want.size(); ++i) ok = want[i] < 0 || want[i] == out->shape[i];
  if (!ok) {
    std::string expect = "(";
    const char* names[] = {"n", "n", "n", "n"};
    for (std::size_t i = 0; i < want.size(); ++i) {
      if (i) expect += ", ";
      expect += want[i] < 0 ? names[i] : std::to_string(want[i]);
    }
    if (want.size() == 1) expect += ",";
    expect += ")";
    *error = path + ": shape " + out->shape_string() + ", expected " + expect;
    return false;
  }
  return true;
}

bool all_finite(const float* v, int64_t n) {
  for (int64_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

}  // namespace

bool read_episode(const std::string& dir, Episode* out, std::string* error) {
  const std::string file = join_path(dir, "episode.json");
  if (!file_exists(file)) {
    *error = file_exists(dir) ? file + ": not found (an episode directory holds episode.json)"
                              : dir + ": episode directory not found";
    return false;
  }
  JsonDocument doc;
  if (!read_json_file(file, &doc, error, kEpisodeJsonLimit)) return false;
  const JsonValue root = doc.root();
  if (!root.is_object()) {
    *error = file + ": the top level must be an object with goal, instructions and frames";
    return false;
  }
  *out = Episode();
  out->dir = dir;
  for (const JsonMember& member : root.members()) {
    const std::string_view key = member.name();
    if (key != "goal" && key != "instructions" && key != "frames") {
      *error = file + ": unknown key " + quoted(key) + " (expected goal, instructions, frames)";
      return false;
    }
  }
  const JsonValue goal = root.find("goal");
  const JsonValue instructions = root.find("instructions");
  const JsonValue frames = root.find("frames");
  if (!goal || !instructions || !frames) {
    *error = file + ": missing \"" + (!goal ? "goal" : !instructions ? "instructions" : "frames") +
             "\"";
    return false;
  }
  if (!get_string(goal, "goal", file, &out->goal, error)) return false;
  if (!instructions.is_array()) {
    *error = file + ": instructions must be an array of strings, found " +
             json_type_name(instructions.type()) + " at " + instructions.where();
    return false;
  }
  std::size_t i = 0;
  for (const JsonValue text : instructions.elements()) {
    out->instructions.emplace_back();
    if (!get_string(text, "instructions[" + std::to_string(i++) + "]", file,
                    &out->instructions.back(), error)) {
      return false;
    }
  }
  if (!frames.is_array()) {
    *error = file + ": frames must be an array, found " + json_type_name(frames.type()) + " at " +
             frames.where();
    return false;
  }
  if (frames.size() > kMaxEpisodeFrames) {
    *error = file + ": " + std::to_string(frames.size()) + " frames, at most " +
             std::to_string(kMaxEpisodeFrames);
    return false;
  }
  out->frames.resize(frames.size());
  i = 0;
  for (const JsonValue frame : frames.elements()) {
    if (!parse_frame(frame, static_cast<int>(i), dir, file, &out->frames[i], error)) return false;
    ++i;
  }
  return true;
}

bool read_view_detections(const std::string& prefix, bool want_masks, lwit::ViewDetections* out,
                          bool* has_masks, std::vector<float>* masks, std::string* error) {
  NpyArray features, scores, labels, boxes;
  if (!load_part(prefix, ".scores.npy", {-1}, &scores, error)) return false;
  const int64_t n = scores.shape[0];
  if (n > lwit::kN) {
    *error = prefix + ".scores.npy: " + std::to_string(n) + " detections, at most " +
             std::to_string(lwit::kN);
    return false;
  }
  if (!load_part(prefix, ".features.npy", {n, lwit::kF}, &features, error) ||
      !load_part(prefix, ".labels.npy", {n}, &labels, error) ||
      !load_part(prefix, ".boxes.npy", {n, 4}, &boxes, error)) {
    return false;
  }
  const struct { const NpyArray* a; const char* suffix; } floats[] = {
      {&scores, ".scores.npy"}, {&features, ".features.npy"}, {&boxes, ".boxes.npy"}};
  for (const auto& part : floats) {
    if (part.a->dtype != NpyDType::kF32) {
      *error = prefix + part.suffix + ": dtype " + npy_dtype_name(part.a->dtype) + ", expected float32";
      return false;
    }
    if (!all_finite(part.a->f32(), part.a->numel())) {
      *error = prefix + part.suffix + ": holds a NaN or infinite value";
      return false;
    }
  }
  if (labels.dtype != NpyDType::kI64 && labels.dtype != NpyDType::kI32) {
    *error = prefix + ".labels.npy: dtype " + npy_dtype_name(labels.dtype) + ", expected int64";
    return false;
  }
  out->count = static_cast<int32_t>(n);
  std::memset(out->boxes, 0, sizeof(out->boxes));
  std::memset(out->labels, 0, sizeof(out->labels));
  std::memset(out->scores, 0, sizeof(out->scores));
  std::memset(out->features, 0, sizeof(out->features));
  for (int i = 0; i < lwit::kN; ++i) out->proposal[i] = -1;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t label = labels.dtype == NpyDType::kI64 ? labels.i64()[i] : labels.i32()[i];
    if (label < 1 || label >= lwit::kC) {
      *error = prefix + ".labels.npy: label " + std::to_string(label) + " at row " +
               std::to_string(i) + " is outside 1.." + std::to_string(lwit::kC - 1);
      return false;
    }
    out->labels[i] = static_cast<int32_t>(label);
    out->scores[i] = scores.f32()[i];
    std::memcpy(out->boxes[i], boxes.f32() + i * 4, 4 * sizeof(float));
    std::memcpy(out->features[i], features.f32() + i * lwit::kF, lwit::kF * sizeof(float));
  }
  *has_masks = false;
  const std::string mask_path = prefix + ".masks.npy";
  struct stat st;
  if (want_masks && lstat(mask_path.c_str(), &st) == 0) {  // a dangling link is an error too
    NpyArray m;
    if (!load_part(prefix, ".masks.npy", {n, lwit::kH, lwit::kW}, &m, error)) return false;
    if (m.dtype != NpyDType::kF32) {
      *error = mask_path + ": dtype " + npy_dtype_name(m.dtype) + ", expected float32";
      return false;
    }
    masks->assign(m.f32(), m.f32() + m.numel());
    *has_masks = true;
  }
  return true;
}

bool load_frame(const Episode& episode, int index, FrameData* out, std::string* error) {
  const EpisodeFrame& frame = episode.frames[static_cast<std::size_t>(index)];
  out->has_detections = frame.has_detections;
  out->has_center_masks = false;
  out->center_masks.clear();
  for (int k = 0; k < lwit::kK; ++k) {
    out->has_image[k] = false;
    if (frame.image[k].empty()) continue;
    if (!load_frame_image(frame.image[k], &out->images[k], error)) {
      *error = "frames[" + std::to_string(index) + "]." + kViewNames[k] + ": " + *error;
      return false;
    }
    out->has_image[k] = true;
  }
  if (!frame.has_detections) return true;
  if (!out->detections) out->detections.reset(new lwit::ViewDetections[lwit::kK]);
  for (int k = 0; k < lwit::kK; ++k) {
    bool has_masks = false;
    if (!read_view_detections(frame.detections[k], k == lwit::kCenter, &out->detections[k],
                              &has_masks, &out->center_masks, error)) {
      *error = "frames[" + std::to_string(index) + "].detections." + kViewNames[k] + ": " + *error;
      return false;
    }
    if (k == lwit::kCenter) out->has_center_masks = has_masks;
  }
  return true;
}

}  // namespace lwit_io
