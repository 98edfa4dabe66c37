/* The lwit C API (C99; usable from C++): the agent of lwit/agent.h behind an opaque
 * handle, for C controllers and foreign-function interfaces (ctypes, cffi).
 *
 *   static unsigned char agent_memory[LWIT_AGENT_MEMORY_BYTES];   (or lwit_agent_size())
 *   void* ws = my_workspace;  (the application's memory, lwit_workspace_size(0) bytes, any alignment)
 *   lwit_mapped_model model;
 *   lwit_agent* agent;
 *   if (lwit_model_map("model.lwt", &model, message) != LWIT_OK) ...
 *   if (lwit_agent_init(agent_memory, sizeof agent_memory, model.data, model.size, ws,
 *                       lwit_workspace_size(0), NULL, &agent) != LWIT_OK)
 *     fprintf(stderr, "%s\n", lwit_agent_message(agent));
 *   lwit_agent_begin_episode(agent, goal, instructions, count, NULL);
 *   lwit_frame frames[LWIT_K];   (each LWIT_W x LWIT_H; lwit_convert_frame() resizes)
 *   lwit_step_result r;
 *   while (lwit_agent_step(agent, frames, &r) == LWIT_OK && !r.done)
 *     printf("%s %s\n", r.action_name, r.has_object ? r.object_name : "");
 *
 * Every call returns an lwit_status code (0 = LWIT_OK); after an error
 * lwit_agent_message() gives the one-line reason. The library makes no heap allocation
 * (lwit_thread_pool_create, in the lwit_threads library, allocates its threads once): the
 * agent lives in the caller's memory, the model is the caller's mapped file, all working
 * memory is the caller's workspace. Pointers in results point into the workspace and are
 * valid until the next step, detect, begin_episode or init of the same agent. An agent is
 * used by one thread at a time; different agents are independent.
 */
#ifndef LWIT_LWIT_H
#define LWIT_LWIT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The library exports these functions (it is built with hidden visibility). */
#if defined(__GNUC__) || defined(__clang__)
#define LWIT_C_API __attribute__((visibility("default")))
#else
#define LWIT_C_API
#endif

/* The compile-time sizes (lwit/sizes.h, SPEC section 1). */
#define LWIT_K 5         /* views per step: center, left, right, up, down */
#define LWIT_N 32        /* detections per view */
#define LWIT_F 1024      /* detection feature size */
#define LWIT_H 300       /* frame height the model takes */
#define LWIT_W 300       /* frame width */
#define LWIT_C 119       /* detector classes = instruction-decoder objects (0 background / None) */
#define LWIT_NA 12       /* robot actions */
#define LWIT_ACTIONS 13  /* robot actions + the virtual COMPLETE (index 12) */
#define LWIT_NO 119      /* instruction-decoder objects */
#define LWIT_LMAX 32     /* most instructions in an episode */
#define LWIT_ALIGNMENT 64  /* a model buffer must start at a multiple of this */
#define LWIT_MESSAGE_BYTES 200
#define LWIT_MAX_UNKNOWN_WORDS 64
/* Memory for one lwit_agent (any alignment): at least lwit_agent_size(), checked. */
#define LWIT_AGENT_MEMORY_BYTES (160u * 1024u)

/* Status codes (lwit::StatusCode). */
typedef enum lwit_status {
  LWIT_OK = 0,
  LWIT_INVALID_ARGUMENT = 1,  /* a null pointer, bad size, bad text, call out of order */
  LWIT_BAD_MODEL = 2,         /* the weight file is truncated, corrupted or inconsistent */
  LWIT_SIZE_MISMATCH = 3,     /* the weight file was built for other sizes */
  LWIT_WORKSPACE_TOO_SMALL = 4,
  LWIT_BAD_INPUT = 5,         /* frames, detections or episode content are invalid */
  LWIT_EPISODE_DONE = 6,      /* a step after the last instruction completed */
  LWIT_INTERNAL = 7
} lwit_status;

/* "ok", "invalid argument", ...; "unknown" outside the enum. */
LWIT_C_API const char* lwit_status_name(int status);

/* Action kinds (meta.action_kinds). */
enum { LWIT_ACTION_NAV = 0, LWIT_ACTION_MANIP = 1, LWIT_ACTION_VIRTUAL = 2 };

/* ---- Frames (lwit/frame.h) ---- */
typedef enum lwit_pixel_format { LWIT_RGB8 = 0, LWIT_BGR8 = 1, LWIT_RGBA8 = 2, LWIT_BGRA8 = 3 } lwit_pixel_format;

/* Row y starts at data + y * stride (bytes); stride >= width * bytes per pixel. */
typedef struct lwit_frame {
  const uint8_t* data;
  int32_t width;
  int32_t height;
  size_t stride;
  int32_t format; /* lwit_pixel_format */
} lwit_frame;

typedef struct lwit_rect {
  int32_t x, y, width, height;
} lwit_rect;

/* Converts `source` (or its crop; NULL = whole frame) into out_width x out_height packed
 * RGB8 at rgb (out_width * out_height * 3 bytes): bilinear, antialiased when shrinking
 * (PIL's BILINEAR resize; lwit/frame.h). message (optional, LWIT_MESSAGE_BYTES): the
 * reason of an error. */
LWIT_C_API int lwit_convert_frame(const lwit_frame* source, const lwit_rect* crop, uint8_t* rgb, int32_t out_width,
                       int32_t out_height, char* message);

/* ---- The model file ---- */
typedef struct lwit_mapped_model {
  const void* data; /* page-aligned read-only mapping; NULL when not mapped */
  size_t size;
} lwit_mapped_model;

/* Maps `path` read-only (POSIX mmap). message (optional, LWIT_MESSAGE_BYTES): the reason
 * of an error, naming the path. */
LWIT_C_API int lwit_model_map(const char* path, lwit_mapped_model* model, char* message);
/* Unmaps (no-op on a model that is not mapped); the agents using it must be done. */
LWIT_C_API void lwit_model_unmap(lwit_mapped_model* model);

/* ---- Threads ---- */
typedef void (*lwit_range_fn)(void* ctx, int64_t begin, int64_t end);
/* A caller's thread pool: parallel_for(user, n, grain, fn, ctx) runs fn(ctx, b, e) over
 * disjoint ranges covering [0, n) (any split; chunks of at least grain items are worth a
 * thread) and returns when all are done; it must not allocate if the whole loop is to be
 * allocation-free. threads: how many may run at once (>= 1). Results are bit-identical for
 * any executor. */
typedef struct lwit_executor {
  int threads;
  void (*parallel_for)(void* user, int64_t n, int64_t grain, lwit_range_fn fn, void* ctx);
  void* user;
} lwit_executor;

/* lwit's default thread pool (library lwit_threads / lwit::threads): allocates and starts
 * threads - 1 threads (0 = one per core); NULL on failure. */
typedef struct lwit_thread_pool lwit_thread_pool;
LWIT_C_API lwit_thread_pool* lwit_thread_pool_create(int threads);
LWIT_C_API void lwit_thread_pool_destroy(lwit_thread_pool* pool);
/* An executor running on the pool (valid while the pool lives). */
LWIT_C_API lwit_executor lwit_thread_pool_executor(lwit_thread_pool* pool);

/* ---- Detections (lwit::ViewDetections: same layout) ---- */
typedef struct lwit_detections {
  int32_t count;               /* 0..LWIT_N valid rows */
  float boxes[LWIT_N][4];      /* x1, y1, x2, y2 in frame pixels */
  int32_t labels[LWIT_N];      /* 1..LWIT_C-1 */
  float scores[LWIT_N];        /* descending */
  float features[LWIT_N][LWIT_F];
  int32_t proposal[LWIT_N];    /* source proposal index; -1 when supplied by the caller */
} lwit_detections;

/* One policy timestep (lwit::PolicyTimestep: same layout). */
typedef struct lwit_timestep {
  int32_t t, instr, action, object, mask_det, p_mask_count;
  float p_action[LWIT_ACTIONS];
  float p_instr_action[LWIT_NA];
  float p_instr_object[LWIT_NO];
  float view_gate[LWIT_K];
  float p_mask[LWIT_N];  /* first p_mask_count entries */
} lwit_timestep;

/* Stage times of one call in milliseconds (lwit::AgentTimings: same layout). */
typedef struct lwit_timings {
  double detector_ms[LWIT_K];
  double detection_ms, policy_ms, mask_ms, total_ms;
} lwit_timings;

typedef struct lwit_step_result {
  int32_t done;                /* the episode finished in this step: no robot action */
  int32_t action;              /* 0..LWIT_NA-1, -1 when done */
  const char* action_name;     /* NUL-terminated; "" when done */
  int32_t object;              /* argmax of the instruction decoder's objects */
  int32_t has_object;          /* a manipulation with a selected center detection: */
  int32_t object_det;          /*   its index in views[0], -1 otherwise */
  int32_t object_label;        /*   its class */
  const char* object_name;     /*   its class name ("" without an object) */
  float object_score;
  float object_box[4];         /*   x1, y1, x2, y2 */
  int32_t has_mask;
  const uint8_t* mask;         /* LWIT_H x LWIT_W, 1 = object, when has_mask */
  const lwit_detections* views;     /* LWIT_K, SPEC view order */
  int32_t timestep_count;           /* policy timesteps run (COMPLETEs first) */
  const lwit_timestep* timesteps;
  lwit_timings timings;
} lwit_step_result;

/* Words of the goal and instructions not in the vocabulary: spans into the caller's text
 * (text -1 = the goal, i = instructions[i]); count is all of them, the first
 * LWIT_MAX_UNKNOWN_WORDS are listed. */
typedef struct lwit_unknown_word {
  int32_t text;
  uint32_t offset, length;
} lwit_unknown_word;
typedef struct lwit_unknown_words {
  int32_t count;
  lwit_unknown_word words[LWIT_MAX_UNKNOWN_WORDS];
} lwit_unknown_words;

/* ---- The agent ---- */
typedef struct lwit_agent lwit_agent;

/* Bytes of caller memory one agent needs (any alignment; <= LWIT_AGENT_MEMORY_BYTES). */
LWIT_C_API size_t lwit_agent_size(void);
/* Bytes of workspace: concurrent = 0 the minimum (views one after another), 1 the size
 * that detects the views in two lanes on an executor of 2+ threads. */
LWIT_C_API size_t lwit_workspace_size(int concurrent);

/* Creates the agent in `memory` and binds the model (used in place, 64-byte aligned:
 * lwit_model_map gives that) and the workspace; executor NULL = the calling thread (the
 * struct is copied). *agent is set whenever memory is usable, also on error, so that
 * lwit_agent_message() tells why; else it is NULL. Memory, model and workspace must stay
 * alive and unchanged while the agent is used; nothing needs freeing but the caller's own
 * memory. */
LWIT_C_API int lwit_agent_init(void* memory, size_t memory_bytes, const void* model, size_t model_bytes, void* workspace,
                    size_t workspace_bytes, const lwit_executor* executor, lwit_agent** agent);

/* The reason of the agent's last error ("" after a success); for a NULL agent, why
 * lwit_agent_init could not use the memory. */
LWIT_C_API const char* lwit_agent_message(const lwit_agent* agent);
LWIT_C_API int lwit_agent_has_detector(const lwit_agent* agent);

/* NUL-terminated names: actions 0..LWIT_ACTIONS-1, objects (classes) 0..LWIT_C-1; "" out
 * of range. action_kind: LWIT_ACTION_NAV, _MANIP or _VIRTUAL. */
LWIT_C_API const char* lwit_agent_action_name(const lwit_agent* agent, int action);
LWIT_C_API const char* lwit_agent_object_name(const lwit_agent* agent, int object);
LWIT_C_API int lwit_agent_action_kind(const lwit_agent* agent, int action);

/* Starts an episode: goal and instructions[0..count) NUL-terminated UTF-8. unknown
 * (optional): which words are not in the vocabulary. */
LWIT_C_API int lwit_agent_begin_episode(lwit_agent* agent, const char* goal, const char* const* instructions, int count,
                             lwit_unknown_words* unknown);

/* One robot step from LWIT_K frames (each LWIT_W x LWIT_H in any format and stride;
 * another size is refused with LWIT_INVALID_ARGUMENT). */
LWIT_C_API int lwit_agent_step(lwit_agent* agent, const lwit_frame* frames, lwit_step_result* out);

/* One robot step from the caller's detections (LWIT_K views). center_masks (optional):
 * views[0].count x LWIT_H x LWIT_W mask probabilities. */
LWIT_C_API int lwit_agent_step_detections(lwit_agent* agent, const lwit_detections* views, const float* center_masks,
                               lwit_step_result* out);

/* Detection only: LWIT_K frames -> views[0..LWIT_K) (caller memory); center_masks
 * (optional, LWIT_N x LWIT_H x LWIT_W floats) receives the center detections' mask
 * probabilities, ready for lwit_agent_step_detections. timings optional. */
LWIT_C_API int lwit_agent_detect(lwit_agent* agent, const lwit_frame* frames, lwit_detections* views, float* center_masks,
                      lwit_timings* timings);

#ifdef __cplusplus
}
#endif

#endif /* LWIT_LWIT_H */
