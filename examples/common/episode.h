// The episode directory of SPEC section 6: episode.json + frames (images, or the caller's
// own detections as .npy files). Everything is validated with one-line errors that name
// the file and the field at fault.
//
// read_episode checks episode.json whole (at most 64 MiB, kMaxEpisodeFrames frames): its
// structure, the view names, and that every path is relative to the episode directory (no
// absolute path, no ".." component). The files a frame names are read and checked by
// load_frame, when the frame is used: a run streams its frames, so that the first action
// comes as quickly for a long episode as for a short one.
//
// episode.json:
//   {"goal": str, "instructions": [str, ...],
//    "frames": [{"center": path, "left": path, "right": path, "up": path, "down": path,
//                "expert_action": name (optional)}, ...]}
// A frame may instead give "detections": {view: prefix, ...} for all five views, with
// prefix.features.npy (n x F float32), prefix.scores.npy (n float32), prefix.labels.npy
// (n int64 or int32), prefix.boxes.npy (n x 4 float32) and, for the center view only and
// optionally, prefix.masks.npy (n x H x W float32), 0 <= n <= N. Such a frame may still name
// a "center" image: it is then used for the overlay pictures only.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "image_io.h"
#include "lwit/detections.h"
#include "lwit/sizes.h"

namespace lwit_io {

// The most frames an episode may hold (bounds the memory of a parsed episode).
constexpr std::size_t kMaxEpisodeFrames = 100000;

// View names in SPEC order (index = lwit::View).
extern const char* const kViewNames[lwit::kK];

struct EpisodeFrame {
  std::string image[lwit::kK];       // full paths; empty when not given
  bool has_detections = false;       // detections given: the detector is skipped
  std::string detections[lwit::kK];  // full path prefixes, when has_detections
  std::string expert_action;         // empty when not given
};

struct Episode {
  std::string dir;
  std::string goal;
  std::vector<std::string> instructions;
  std::vector<EpisodeFrame> frames;
};

// Reads and checks DIR/episode.json (structure, types, view names; not the files it names).
bool read_episode(const std::string& dir, Episode* out, std::string* error);

// One frame's content, loaded and checked.
struct FrameData {
  bool has_image[lwit::kK] = {};
  Image images[lwit::kK];  // 300 x 300 RGB
  bool has_detections = false;
  std::unique_ptr<lwit::ViewDetections[]> detections;  // kK views, when has_detections
  bool has_center_masks = false;
  std::vector<float> center_masks;  // detections[0].count x H x W probabilities
};

bool load_frame(const Episode& episode, int index, FrameData* out, std::string* error);

// Reads one view's detections from prefix.*.npy (masks: center view only, when present).
bool read_view_detections(const std::string& prefix, bool want_masks, lwit::ViewDetections* out,
                          bool* has_masks, std::vector<float>* masks, std::string* error);

}  // namespace lwit_io
