/* The C API (lwit/lwit.h) from a C99 program: errors with codes and messages, names,
 * unknown words, frames converted from a camera-sized BGRA image, step, detect +
 * step_detections, and the same bits on the default thread pool as on the calling thread.
 *
 *   test_capi MODEL.lwt      (exit 0 when every check passes) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lwit/lwit.h"

static int failures = 0;

#define CHECK(cond)                                                       \
  do {                                                                    \
    if (!(cond)) {                                                        \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                         \
    }                                                                     \
  } while (0)

#define CAM_W 640
#define CAM_H 480

static unsigned char agent_memory[LWIT_AGENT_MEMORY_BYTES];

/* A camera-sized BGRA8 test image with padded rows. */
static uint8_t* make_camera(size_t* stride) {
  uint8_t* pixels;
  int x, y;
  *stride = CAM_W * 4 + 32;
  pixels = (uint8_t*)malloc(*stride * CAM_H);
  if (!pixels) return NULL;
  for (y = 0; y < CAM_H; ++y) {
    for (x = 0; x < CAM_W; ++x) {
      uint8_t* p = pixels + (size_t)y * *stride + (size_t)x * 4;
      p[0] = (uint8_t)(x * 255 / CAM_W);       /* blue */
      p[1] = (uint8_t)(y * 255 / CAM_H);       /* green */
      p[2] = (uint8_t)((x * 7 + y * 3) % 256); /* red */
      p[3] = 255;
    }
  }
  return pixels;
}

static int same_steps(const lwit_step_result* a, const lwit_step_result* b) {
  return a->action == b->action && a->object == b->object && a->object_det == b->object_det &&
         a->timestep_count == b->timestep_count &&
         memcmp(a->timesteps, b->timesteps, sizeof(lwit_timestep) * (size_t)a->timestep_count) == 0;
}

int main(int argc, char** argv) {
  char message[LWIT_MESSAGE_BYTES];
  lwit_mapped_model model;
  lwit_agent* agent = NULL;
  void* workspace;
  size_t ws_bytes = lwit_workspace_size(1);
  size_t stride;
  uint8_t* camera;
  static uint8_t rgb[LWIT_K][LWIT_W * LWIT_H * 3];
  lwit_frame frames[LWIT_K];
  lwit_frame source;
  lwit_step_result r, again;
  lwit_unknown_words unknown;
  lwit_timestep first[LWIT_LMAX];
  int first_count, first_action, k, i, code;
  const char* goal = "heat the potato in the flumox";
  const char* instructions[] = {"walk to the counter", "pick up the potato", "put it in the microwave"};
  lwit_detections* views;
  float* masks;
  lwit_thread_pool* pool;
  lwit_executor executor;

  if (argc != 2) {
    fprintf(stderr, "usage: test_capi MODEL.lwt\n");
    return 2;
  }
  CHECK(strcmp(lwit_status_name(LWIT_BAD_MODEL), "bad model file") == 0);
  CHECK(lwit_agent_size() <= sizeof agent_memory);

  /* Errors: codes and one-line messages. */
  CHECK(lwit_model_map("/nonexistent.lwt", &model, message) == LWIT_INVALID_ARGUMENT);
  CHECK(strstr(message, "/nonexistent.lwt: cannot open") != NULL);
  CHECK(lwit_agent_init(NULL, 0, NULL, 0, NULL, 0, NULL, &agent) == LWIT_INVALID_ARGUMENT);
  CHECK(agent == NULL && strstr(lwit_agent_message(agent), "lwit_agent_size") != NULL);

  code = lwit_model_map(argv[1], &model, message);
  if (code != LWIT_OK) {
    fprintf(stderr, "%s\n", message);
    return 1;
  }
  workspace = malloc(ws_bytes);
  if (!workspace) return 1;
  CHECK(lwit_agent_init(agent_memory, sizeof agent_memory, model.data, model.size, workspace, 1000, NULL, &agent) ==
        LWIT_WORKSPACE_TOO_SMALL);
  CHECK(agent != NULL && strstr(lwit_agent_message(agent), "too small") != NULL);
  code = lwit_agent_init(agent_memory, sizeof agent_memory, model.data, model.size, workspace, ws_bytes, NULL, &agent);
  if (code != LWIT_OK) {
    fprintf(stderr, "init: %s\n", lwit_agent_message(agent));
    return 1;
  }
  CHECK(lwit_agent_has_detector(agent));
  CHECK(strcmp(lwit_agent_message(agent), "") == 0);

  /* Names: NUL-terminated C strings. */
  for (i = 0; i < LWIT_ACTIONS; ++i) CHECK(strlen(lwit_agent_action_name(agent, i)) > 0);
  CHECK(lwit_agent_action_kind(agent, LWIT_ACTIONS - 1) == LWIT_ACTION_VIRTUAL);
  CHECK(strlen(lwit_agent_object_name(agent, 1)) > 0);
  CHECK(strcmp(lwit_agent_action_name(agent, LWIT_ACTIONS), "") == 0);

  /* Unknown words, as spans of the caller's text. */
  memset(frames, 0, sizeof frames);
  CHECK(lwit_agent_step(agent, frames, &r) == LWIT_INVALID_ARGUMENT); /* null pixels */
  CHECK(strstr(lwit_agent_message(agent), "frame 0 (center) is null") != NULL);
  CHECK(lwit_agent_begin_episode(agent, goal, instructions, 3, &unknown) == LWIT_OK);
  CHECK(unknown.count == 1);
  CHECK(unknown.words[0].text == -1 && unknown.words[0].length == 6 &&
        strncmp(goal + unknown.words[0].offset, "flumox", 6) == 0);
  CHECK(lwit_agent_begin_episode(agent, "", instructions, 3, NULL) == LWIT_BAD_INPUT);
  CHECK(strstr(lwit_agent_message(agent), "goal") != NULL);

  /* Frames: a 640x480 BGRA camera frame, five crops converted to 300x300 RGB. */
  camera = make_camera(&stride);
  if (!camera) return 1;
  source.data = camera;
  source.width = CAM_W;
  source.height = CAM_H;
  source.stride = stride;
  source.format = LWIT_BGRA8;
  for (k = 0; k < LWIT_K; ++k) {
    lwit_rect crop;
    crop.x = 20 * k;
    crop.y = 10 * k;
    crop.width = 400;
    crop.height = 400;
    CHECK(lwit_convert_frame(&source, &crop, rgb[k], LWIT_W, LWIT_H, message) == LWIT_OK);
    frames[k].data = rgb[k];
    frames[k].width = LWIT_W;
    frames[k].height = LWIT_H;
    frames[k].stride = LWIT_W * 3;
    frames[k].format = LWIT_RGB8;
  }
  {
    lwit_rect outside = {600, 0, 100, 100};
    CHECK(lwit_convert_frame(&source, &outside, rgb[0], LWIT_W, LWIT_H, message) == LWIT_INVALID_ARGUMENT);
    CHECK(strstr(message, "crop") != NULL);
    CHECK(lwit_convert_frame(&source, NULL, rgb[0], LWIT_W, LWIT_H, NULL) == LWIT_OK);
  }
  /* The camera frame itself is refused: the model takes 300x300. */
  {
    lwit_frame wrong[LWIT_K];
    memcpy(wrong, frames, sizeof wrong);
    wrong[2] = source;
    CHECK(lwit_agent_step(agent, wrong, &r) == LWIT_INVALID_ARGUMENT);
    CHECK(strstr(lwit_agent_message(agent), "frame 2 (right) is 640x480") != NULL);
  }

  code = lwit_agent_step(agent, frames, &r);
  CHECK(code == LWIT_OK);
  if (code != LWIT_OK) {
    fprintf(stderr, "step: %s\n", lwit_agent_message(agent));
    return 1;
  }
  CHECK(!r.done && r.action >= 0 && r.action < LWIT_NA);
  CHECK(strcmp(r.action_name, lwit_agent_action_name(agent, r.action)) == 0);
  CHECK(r.timestep_count >= 1 && r.timesteps != NULL && r.views != NULL);
  CHECK(r.timings.total_ms > 0 && r.timings.detector_ms[0] > 0 && r.timings.policy_ms > 0);
  printf("step: %s%s%s (%d timesteps, %.1f ms: detection %.1f, policy %.1f, mask %.1f)\n", r.action_name,
         r.has_object ? " " : "", r.object_name, r.timestep_count, r.timings.total_ms, r.timings.detection_ms,
         r.timings.policy_ms, r.timings.mask_ms);
  first_count = r.timestep_count;
  first_action = r.action;
  memcpy(first, r.timesteps, sizeof(lwit_timestep) * (size_t)first_count);

  /* detect + step_detections: the same policy records as step. */
  views = (lwit_detections*)malloc(sizeof(lwit_detections) * LWIT_K);
  masks = (float*)malloc(sizeof(float) * LWIT_N * LWIT_H * LWIT_W);
  if (!views || !masks) return 1;
  CHECK(lwit_agent_detect(agent, frames, views, masks, NULL) == LWIT_OK);
  CHECK(lwit_agent_begin_episode(agent, goal, instructions, 3, NULL) == LWIT_OK);
  CHECK(lwit_agent_step_detections(agent, views, masks, &again) == LWIT_OK);
  CHECK(again.action == first_action && again.timestep_count == first_count &&
        memcmp(again.timesteps, first, sizeof(lwit_timestep) * (size_t)first_count) == 0);

  /* The default thread pool (two lanes): the same bits. */
  pool = lwit_thread_pool_create(2);
  CHECK(pool != NULL);
  executor = lwit_thread_pool_executor(pool);
  CHECK(executor.threads == 2);
  CHECK(lwit_agent_init(agent_memory, sizeof agent_memory, model.data, model.size, workspace, ws_bytes, &executor,
                        &agent) == LWIT_OK);
  CHECK(lwit_agent_begin_episode(agent, goal, instructions, 3, NULL) == LWIT_OK);
  CHECK(lwit_agent_step(agent, frames, &again) == LWIT_OK);
  r.timesteps = first;
  CHECK(same_steps(&r, &again));

  lwit_thread_pool_destroy(pool);
  free(views);
  free(masks);
  free(camera);
  free(workspace);
  lwit_model_unmap(&model);
  CHECK(model.data == NULL);
  if (failures) fprintf(stderr, "%d checks failed\n", failures);
  return failures ? 1 : 0;
}
