// The episode parser of lwit_io (examples/common/episode.*): read_episode on an arbitrary
// episode.json, then load_frame on its first frames. The episode directory also holds the
// files the seeds name (frame images and .npy detections, made by make_seeds.py into
// seeds/episode_files/), so that mutated episodes reach the frame loading too.
#include <dirent.h>

#include <string>
#include <vector>

#include "episode.h"
#include "file_util.h"
#include "fuzz_util.h"
#include "status_check.h"

namespace {

// The episode directory: a private copy of the staged files.
const std::string& episode_dir() {
  static const std::string dir = [] {
    const char* env = std::getenv("LWIT_FUZZ_EPISODE_FILES");
    const std::string from = env && *env ? env : LWIT_FUZZ_EPISODE_FILES;
    const std::string to = lwit_fuzz::scratch_dir() + "/episode";
    if (mkdir(to.c_str(), 0700) != 0) lwit_fuzz::die("cannot create " + to);
    DIR* d = opendir(from.c_str());
    if (!d) lwit_fuzz::die(from + ": missing (scripts/fuzz.sh makes it with fuzz/make_seeds.py)");
    while (const dirent* e = readdir(d)) {
      const std::string name = e->d_name;
      if (name == "." || name == "..") continue;
      std::vector<uint8_t> bytes;
      std::string error;
      if (!lwit_io::read_file(from + "/" + name, &bytes, &error)) lwit_fuzz::die(error);
      lwit_fuzz::write_whole(to + "/" + name, bytes.data(), bytes.size());
    }
    closedir(d);
    return to;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string& dir = episode_dir();
  lwit_fuzz::write_whole(dir + "/episode.json", data, size);
  lwit_io::Episode episode;
  std::string error;
  if (!lwit_io::read_episode(dir, &episode, &error)) {
    lwit_fuzz::check(!error.empty() && error.find('\n') == std::string::npos,
                     "read_episode: a refusal's message is empty or not one line");
    return 0;
  }
  const std::size_t frames = episode.frames.size() < 2 ? episode.frames.size() : 2;
  for (std::size_t i = 0; i < frames; ++i) {
    lwit_io::FrameData frame;
    if (!lwit_io::load_frame(episode, static_cast<int>(i), &frame, &error)) {
      lwit_fuzz::check(!error.empty() && error.find('\n') == std::string::npos,
                       "load_frame: a refusal's message is empty or not one line");
      break;
    }
    if (frame.has_detections) {
      for (int k = 0; k < lwit::kK; ++k) {
        const int32_t n = frame.detections[k].count;
        lwit_fuzz::check(n >= 0 && n <= lwit::kN, "load_frame: detection count outside 0..kN");
      }
      if (frame.has_center_masks) {
        lwit_fuzz::check(frame.center_masks.size() ==
                             static_cast<std::size_t>(frame.detections[0].count) * lwit::kH * lwit::kW,
                         "load_frame: center masks are not count x H x W");
      }
    }
  }
  return 0;
}
