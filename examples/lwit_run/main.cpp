// lwit-run: runs the LWIT agent over an episode directory (SPEC section 6).
//
//   lwit-run --model MODEL.lwt --episode EPISODE_DIR [--out OUT_DIR] [--threads N]
//
// stdout: one line per robot action. OUT_DIR (only written when given): trace.jsonl,
// detections.jsonl, and a mask + overlay PNG per manipulation. Exit 0 when the episode is
// done or the frames run out; otherwise non-zero with a one-line reason on stderr
// (1: the model, the episode or the run failed; 2: bad command line).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "episode.h"
#include "file_util.h"
#include "lwit/agent.h"
#include "lwit/mapped_model.h"
#include "run_outputs.h"
#if LWIT_HAVE_THREAD_POOL
#include "lwit/thread_pool.h"
#endif

namespace {

const char kUsage[] =
    "usage: lwit-run --model MODEL.lwt --episode EPISODE_DIR [--out OUT_DIR] [--threads N]\n"
    "  Runs the LWIT agent on the episode's frames (one frame per robot action) and prints\n"
    "  one line per robot action. With --out, writes trace.jsonl, detections.jsonl and a\n"
    "  mask + overlay PNG per manipulation into OUT_DIR. --threads: 1 by default, 0 = all\n"
    "  cores; results are identical for any thread count.\n";

struct Args {
  std::string model, episode, out;
  int threads = 1;
};

int usage_error(const std::string& why) {
  std::fprintf(stderr, "lwit-run: %s (see lwit-run --help)\n", why.c_str());
  return 2;
}

int fail(const std::string& why) {
  std::fprintf(stderr, "lwit-run: %s\n", why.c_str());
  return 1;
}

// Returns -1 when parsed, else the exit code.
int parse_args(int argc, char** argv, Args* args) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    std::string* target = a == "--model" ? &args->model : a == "--episode" ? &args->episode
                          : a == "--out" ? &args->out : nullptr;
    if (!target && a != "--threads") return usage_error("unknown argument '" + a + "'");
    if (i + 1 >= argc || argv[i + 1][0] == '\0') return usage_error(a + " needs a value");
    const std::string value = argv[++i];
    if (target) {
      *target = value;
      continue;
    }
    char* end = nullptr;
    const long n = std::strtol(value.c_str(), &end, 10);
    if (*end != '\0' || n < 0 || n > 1024) {
      return usage_error("--threads needs a number 0..1024, got '" + value + "'");
    }
    args->threads = static_cast<int>(n);
  }
  if (args->model.empty()) return usage_error("--model MODEL.lwt is required");
  if (args->episode.empty()) return usage_error("--episode EPISODE_DIR is required");
  return -1;
}

// The caller's workspace: one allocation, made once, 64-byte aligned. The concurrent size
// (a second detector arena and a region for the center's pyramid): with --threads >= 2 the
// agent detects the views in two one-thread lanes. At 1 thread that extra memory is never
// touched, so its pages are never resident.
struct Workspace {
  static constexpr std::size_t kBytes = lwit::kAgentConcurrentWorkspaceBytes;
  void* data = nullptr;
  Workspace() { data = std::aligned_alloc(lwit::kAlignment, kBytes); }
  ~Workspace() { std::free(data); }
};

std::string status_text(const lwit::Status& s) { return s.message; }

}  // namespace

int main(int argc, char** argv) {
  Args args;
  const int parsed = parse_args(argc, argv, &args);
  if (parsed >= 0) return parsed;

  std::string error;
  lwit::MappedModel model_file;
  lwit::Status s = model_file.open(args.model.c_str());
  if (!s.ok()) return fail(status_text(s));

  Workspace workspace;
  if (!workspace.data) return fail("cannot allocate the agent workspace");
  std::unique_ptr<lwit::Agent> agent(new lwit::Agent());
  s = agent->init(model_file.data(), model_file.size(), workspace.data, Workspace::kBytes);
  if (!s.ok()) return fail(args.model + ": " + status_text(s));

  lwit_run::Names names;
  names.agent = agent.get();

  // Read and check the whole episode before running, so that a bad frame is reported
  // before any action is printed. Frames are then loaded again one at a time as they are
  // used, so memory does not grow with the episode's length.
  lwit_io::Episode episode;
  if (!lwit_io::read_episode(args.episode, &episode, &error)) return fail(error);
  const std::size_t frame_count = episode.frames.size();
  auto load = [&](std::size_t i, lwit_io::FrameData* f) {
    *f = lwit_io::FrameData();
    if (lwit_io::load_frame(episode, static_cast<int>(i), f, &error)) return true;
    error = lwit_io::join_path(args.episode, "episode.json") + ": " + error;
    return false;
  };
  for (std::size_t i = 0; i < frame_count; ++i) {
    lwit_io::FrameData checked;
    if (!load(i, &checked)) return fail(error);
    if (!checked.has_detections && !agent->has_detector()) {
      return fail(args.model + " has no detector, and frames[" + std::to_string(i) +
                  "] gives images (give \"detections\" or use a model with a detector)");
    }
  }

  std::unique_ptr<lwit::Executor> pool;
#if LWIT_HAVE_THREAD_POOL
  if (args.threads != 1) pool.reset(new lwit::ThreadPool(args.threads));
#else
  if (args.threads != 1) return usage_error("this build has no thread pool: use --threads 1");
#endif
  lwit::Executor& executor = pool ? *pool : lwit::serial_executor();

  std::vector<const char*> instructions;
  for (const std::string& text : episode.instructions) instructions.push_back(text.c_str());
  int unknown = 0;
  s = agent->begin_episode(episode.goal.c_str(), instructions.data(),
                           static_cast<int>(instructions.size()), executor, &unknown);
  if (!s.ok()) return fail(lwit_io::join_path(args.episode, "episode.json") + ": " + status_text(s));
  if (unknown > 0) {
    std::fprintf(stderr, "lwit-run: note: %d word%s of the goal and instructions %s not in the "
                 "model's vocabulary\n", unknown, unknown == 1 ? "" : "s", unknown == 1 ? "is" : "are");
  }

  lwit_run::RunOutputs outputs;
  if (!outputs.open(args.out, &error)) return fail(error);

  lwit::AgentStepResult r;
  lwit_io::FrameData f;
  for (std::size_t i = 0; i < frame_count; ++i) {
    if (!load(i, &f)) return fail(error);
    if (f.has_detections) {
      s = agent->step_detections(f.detections.get(), f.has_center_masks ? f.center_masks.data() : nullptr,
                                 executor, &r);
    } else {
      lwit::Frame views[lwit::kK];
      for (int k = 0; k < lwit::kK; ++k) {
        const lwit_io::Image& image = f.images[k];
        views[k] = lwit::packed_frame(image.pixels.data(), image.width, image.height, lwit::PixelFormat::kRGB8);
      }
      s = agent->step(views, executor, &r);
    }
    if (!s.ok()) return fail("frames[" + std::to_string(i) + "]: " + status_text(s));

    const int frame = static_cast<int>(i);
    std::string mask_png;
    if (!outputs.write_detections(frame, r.views, &error) ||
        !outputs.write_step(frame, r, names, f.has_image[lwit::kCenter] ? &f.images[lwit::kCenter] : nullptr,
                            &mask_png, &error)) {
      return fail(error);
    }
    if (r.done) break;

    std::string line = "frame " + std::to_string(frame) + ": " + names.action(r.action);
    if (r.has_object) {
      char detail[160];
      std::snprintf(detail, sizeof(detail), " %s (detection %d, score %.3f, box %.1f %.1f %.1f %.1f)",
                    names.label(r.object_label).c_str(), r.object_det,
                    static_cast<double>(r.object_score), static_cast<double>(r.object_box[0]),
                    static_cast<double>(r.object_box[1]), static_cast<double>(r.object_box[2]),
                    static_cast<double>(r.object_box[3]));
      line += detail;
      if (!mask_png.empty()) line += " mask " + mask_png;
    } else if (r.policy->timesteps[r.policy->timestep_count - 1].mask_det < 0 &&
               r.action >= 0 && agent->action_kind(r.action) == lwit::ActionKind::kManip) {
      line += " (no center-view detection: no object)";
    }
    if (!episode.frames[i].expert_action.empty()) line += " [expert: " + episode.frames[i].expert_action + "]";
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  }
  if (!outputs.close(&error)) return fail(error);
  return 0;
}
