// A consumer of the installed (or add_subdirectory'd) lwit: only the public headers and
// the lwit::lwit + lwit::threads libraries. Loads a weight file, starts an episode and runs
// one step on caller-supplied (empty) detections, then prints the library version and the
// action (or done). Exit status 0 only if every call succeeded.
//   lwit_consumer <model.lwt>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "lwit/agent.h"
#include "lwit/thread_pool.h"
#include "lwit/version.h"

static_assert(LWIT_VERSION == LWIT_VERSION_NUMBER(LWIT_VERSION_MAJOR, LWIT_VERSION_MINOR,
                                                  LWIT_VERSION_PATCH),
              "version macros agree");

namespace {

// The weight file in 64-byte aligned memory (ModelFile::open's rule).
void* read_model(const char* path, std::size_t* size) {
  std::FILE* f = std::fopen(path, "rb");
  if (f == nullptr) return nullptr;
  void* data = nullptr;
  if (std::fseek(f, 0, SEEK_END) == 0) {
    long bytes = std::ftell(f);
    std::size_t rounded = (static_cast<std::size_t>(bytes) + 63) / 64 * 64;
    if (bytes > 0 && std::fseek(f, 0, SEEK_SET) == 0 &&
        (data = std::aligned_alloc(64, rounded)) != nullptr &&
        std::fread(data, 1, static_cast<std::size_t>(bytes), f) != static_cast<std::size_t>(bytes)) {
      std::free(data);
      data = nullptr;
    }
    *size = static_cast<std::size_t>(bytes);
  }
  std::fclose(f);
  return data;
}

int fail(const char* what, const lwit::Status& s) {
  std::fprintf(stderr, "lwit_consumer: %s: %s: %s\n", what, lwit::status_code_name(s.code),
               s.message);
  return 1;
}

alignas(64) uint8_t g_workspace[lwit::kAgentWorkspaceBytes];
lwit::Agent g_agent;
lwit::ViewDetections g_views[lwit::kK];  // count 0: every view empty

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lwit_consumer <model.lwt>\n");
    return 2;
  }
  std::size_t size = 0;
  void* model = read_model(argv[1], &size);
  if (model == nullptr) {
    std::fprintf(stderr, "lwit_consumer: cannot read %s\n", argv[1]);
    return 1;
  }
  lwit::ThreadPool pool(2);
  lwit::Status s = g_agent.init(model, size, g_workspace, sizeof(g_workspace));
  if (!s.ok()) return fail("init", s);
  const char* instructions[] = {"go to the table", "pick up the apple"};
  int unknown = 0;
  s = g_agent.begin_episode("put an apple on the table", instructions, 2, pool, &unknown);
  if (!s.ok()) return fail("begin_episode", s);
  lwit::AgentStepResult r;
  s = g_agent.step_detections(g_views, nullptr, pool, &r);
  if (!s.ok()) return fail("step_detections", s);
  // Which action depends on the weights: any robot action, or done (every instruction
  // completed at once), is a successful step.
  const lwit::StringList& names = g_agent.model().action_names();
  if (!r.done && (r.action < 0 || static_cast<uint32_t>(r.action) >= names.count)) {
    std::fprintf(stderr, "lwit_consumer: action %d is out of range\n", static_cast<int>(r.action));
    return 1;
  }
  std::printf("lwit %s (%d.%d.%d): %s %.*s\n", LWIT_VERSION_STRING, LWIT_VERSION_MAJOR,
              LWIT_VERSION_MINOR, LWIT_VERSION_PATCH, r.done ? "done" : "action",
              r.done ? 0 : static_cast<int>(names.len(r.action)), r.done ? "" : names.str(r.action));
  std::free(model);
  return 0;
}
