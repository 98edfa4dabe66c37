// lwit-run: runs the LWIT agent over an episode directory (SPEC section 6).
//
//   lwit-run --model MODEL.lwt --episode EPISODE_DIR [--out OUT_DIR] [--threads N]
//
// stdout: one line per robot action. OUT_DIR (only written when given): trace.jsonl,
// detections.jsonl, and a mask + overlay PNG per manipulation. Exit 0 when the episode is
// done or the frames run out; otherwise non-zero with a one-line reason on stderr
// (1: the model, the episode, an output or the run failed; 2: bad command line; 130/143:
// interrupted by SIGINT/SIGTERM, after the current frame's lines were written whole).
//
// episode.json is checked whole before the first step; each frame's files are read and
// checked when the frame is used, so the first action comes as quickly for a long episode
// as for a short one, and a bad file in frame i stops the run after the actions of the
// frames before it (see episode.h).
#include <signal.h>

#include <cerrno>
#include <cmath>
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
#include "text.h"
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

// why as one line: text from the input is already quoted(); anything else that could break
// the line is escaped here.
std::string one_line(const std::string& why) {
  bool plain = lwit_io::is_valid_utf8(why);
  for (const char c : why) plain = plain && static_cast<unsigned char>(c) >= 0x20 && c != 0x7F;
  return plain ? why : lwit_io::escape_for_line(why);
}

int usage_error(const std::string& why) {
  std::fprintf(stderr, "lwit-run: %s (see lwit-run --help)\n", one_line(why).c_str());
  return 2;
}

int fail(const std::string& why) {
  std::fprintf(stderr, "lwit-run: %s\n", one_line(why).c_str());
  return 1;
}

// The signal that asked the run to stop (SIGINT, SIGTERM), or 0. The handler only records
// it; the run stops between frames, after the current frame's lines are written whole. A
// second signal (SA_RESETHAND) ends the process at once.
volatile sig_atomic_t g_stop_signal = 0;

void on_stop_signal(int signo) { g_stop_signal = signo; }

void install_stop_handlers() {
  struct sigaction sa = {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// Returns -1 when parsed, else the exit code.
int parse_args(int argc, char** argv, Args* args) {
  std::vector<std::string> seen;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    std::string* target = a == "--model" ? &args->model : a == "--episode" ? &args->episode
                          : a == "--out" ? &args->out : nullptr;
    if (!target && a != "--threads") return usage_error("unknown argument " + lwit_io::quoted(a));
    for (const std::string& s : seen) {
      if (s == a) return usage_error(a + " is given twice");
    }
    seen.push_back(a);
    if (i + 1 >= argc || argv[i + 1][0] == '\0') return usage_error(a + " needs a value");
    const std::string value = argv[++i];
    if (target) {
      *target = value;
      continue;
    }
    char* end = nullptr;
    const long n = std::strtol(value.c_str(), &end, 10);
    if (*end != '\0' || n < 0 || n > 1024) {
      return usage_error("--threads needs a number 0..1024, got " + lwit_io::quoted(value));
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

bool all_finite(const float* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

// A non-finite probability, score or box is an error, never an action.
bool result_is_finite(const lwit::AgentStepResult& r) {
  const lwit::PolicyStepResult& p = *r.policy;
  for (int i = 0; i < p.timestep_count; ++i) {
    const lwit::PolicyTimestep& ts = p.timesteps[i];
    if (!all_finite(ts.p_action, lwit::kActions) || !all_finite(ts.p_instr_action, lwit::kNA) ||
        !all_finite(ts.p_instr_object, lwit::kNO) || !all_finite(ts.view_gate, lwit::kK) ||
        !all_finite(ts.p_mask, ts.p_mask_count)) {
      return false;
    }
  }
  return !r.has_object || (std::isfinite(r.object_score) && all_finite(r.object_box, 4));
}

// The stdout line of one robot action.
std::string action_line(int frame, const lwit::AgentStepResult& r, const lwit_run::Names& names,
                        const lwit::Agent& agent, const std::string& mask_png,
                        const std::string& expert_action) {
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
  } else if (r.policy->timesteps[r.policy->timestep_count - 1].mask_det < 0 && r.action >= 0 &&
             agent.action_kind(r.action) == lwit::ActionKind::kManip) {
    line += " (no center-view detection: no object)";
  }
  if (!expert_action.empty()) line += " [expert: " + lwit_io::escape_for_line(expert_action) + "]";
  return line;
}

// What the run needs besides the agent.
struct Run {
  const Args& args;
  const lwit_io::Episode& episode;
  const lwit_run::Names& names;
  lwit::Agent& agent;
  lwit::Executor& executor;
  lwit_run::RunOutputs& outputs;
};

// Steps through the frames (loading each when it is used). Returns the exit code; *frames_run
// counts the frames whose lines were written.
int run_frames(const Run& run, std::size_t* frames_run) {
  std::string error;
  lwit::AgentStepResult r;
  lwit_io::FrameData f;
  const std::string episode_json = lwit_io::join_path(run.args.episode, "episode.json");
  for (std::size_t i = 0; i < run.episode.frames.size(); ++i) {
    if (g_stop_signal) return 128 + g_stop_signal;
    f = lwit_io::FrameData();
    if (!lwit_io::load_frame(run.episode, static_cast<int>(i), &f, &error)) {
      return fail(episode_json + ": " + error);
    }
    lwit::Status s;
    if (f.has_detections) {
      s = run.agent.step_detections(f.detections.get(),
                                    f.has_center_masks ? f.center_masks.data() : nullptr, run.executor, &r);
    } else {
      lwit::Frame views[lwit::kK];
      for (int k = 0; k < lwit::kK; ++k) {
        const lwit_io::Image& image = f.images[k];
        views[k] = lwit::packed_frame(image.pixels.data(), image.width, image.height, lwit::PixelFormat::kRGB8);
      }
      s = run.agent.step(views, run.executor, &r);
    }
    const std::string at = "frames[" + std::to_string(i) + "]: ";
    if (!s.ok()) return fail(at + status_text(s));
    if (!result_is_finite(r)) {
      return fail(at + "the model gave a non-finite probability, score or box (no action taken)");
    }
    const int frame = static_cast<int>(i);
    std::string mask_png;
    const lwit_io::Image* center = f.has_image[lwit::kCenter] ? &f.images[lwit::kCenter] : nullptr;
    if (!run.outputs.write_detections(frame, r.views, &error) ||
        !run.outputs.write_step(frame, r, run.names, center, &mask_png, &error)) {
      return fail(error);
    }
    *frames_run = i + 1;
    if (r.done) break;
    const std::string line = action_line(frame, r, run.names, run.agent, mask_png,
                                         run.episode.frames[i].expert_action);
    if (std::printf("%s\n", line.c_str()) < 0 || std::fflush(stdout) != 0) {
      return fail(std::string("stdout: write error: ") + std::strerror(errno));
    }
  }
  return g_stop_signal ? 128 + g_stop_signal : 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  const int parsed = parse_args(argc, argv, &args);
  if (parsed >= 0) return parsed;
  install_stop_handlers();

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

  // episode.json is checked whole here; the frames' files when they are used.
  lwit_io::Episode episode;
  if (!lwit_io::read_episode(args.episode, &episode, &error)) return fail(error);
  for (std::size_t i = 0; i < episode.frames.size(); ++i) {
    if (!episode.frames[i].has_detections && !agent->has_detector()) {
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
  // What runs, once, for a file with a detector (the precision is the file's).
  if (agent->has_detector()) {
    std::fprintf(stderr, "lwit-run: %s detector (%s body), %s policy\n", agent->detector_precision(),
                 agent->detector_kernel_body(), agent->policy_precision());
  }
  std::size_t frames_run = 0;
  const int code = run_frames({args, episode, names, *agent, executor, outputs}, &frames_run);
  if (code == 0) return outputs.finish(true, &error) ? 0 : fail(error);
  // A failed run has said why (one line); its partial outputs are kept as well as possible.
  const bool kept = outputs.finish(false, &error);
  if (code > 128) {
    fail(std::string("interrupted by ") + (code == 128 + SIGINT ? "SIGINT" : "SIGTERM") + " after " +
         std::to_string(frames_run) + " frame" + (frames_run == 1 ? "" : "s") +
         (outputs.enabled() && kept ? "; the lines written are whole, in trace.jsonl.partial and "
                                      "detections.jsonl.partial" : ""));
  }
  return code;
}
