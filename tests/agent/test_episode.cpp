// lwit_io's images, file mapping and episode directories: good input loads, every kind of
// bad input is refused with a one-line message naming the file and the fault.
#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "episode.h"
#include "file_util.h"
#include "image_io.h"
#include "mapped_file.h"
#include "npy.h"
#include "overlay.h"

namespace {

// A fresh temporary directory per test case.
struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/lwit_test_episode_XXXXXX";
    REQUIRE(mkdtemp(tmpl) != nullptr);
    path = tmpl;
  }
  ~TempDir() { CHECK(std::system(("rm -rf '" + path + "'").c_str()) == 0); }
  std::string operator/(const std::string& name) const { return path + "/" + name; }
};

void write_text(const std::string& path, const std::string& text) {
  std::string error;
  REQUIRE(lwit_io::write_file(path, text.data(), text.size(), &error));
}

void write_image(const std::string& path, int w, int h, int channels, uint8_t value = 90) {
  lwit_io::Image img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.pixels.assign(static_cast<std::size_t>(w) * h * channels, value);
  std::string error;
  REQUIRE(lwit_io::write_png(path, img, &error));
}

const char* kViews[] = {"center", "left", "right", "up", "down"};

// episode.json with one frame of five images called <view>.png, and the images.
std::string image_frame() {
  std::string f = "{";
  for (int k = 0; k < 5; ++k) f += std::string(k ? ", " : "") + "\"" + kViews[k] + "\": \"" + kViews[k] + ".png\"";
  return f + ", \"expert_action\": \"MoveAhead_25\"}";
}
std::string episode_json(const std::string& frames) {
  return "{\"goal\": \"Put an apple on the table.\", \"instructions\": [\"Walk to the counter.\", "
         "\"Pick up the apple.\"], \"frames\": [" + frames + "]}";
}
void write_views(const TempDir& dir) {
  for (const char* v : kViews) write_image(dir / (std::string(v) + ".png"), 300, 300, 3);
}

std::string episode_error(const TempDir& dir) {
  lwit_io::Episode ep;
  std::string error;
  if (lwit_io::read_episode(dir.path, &ep, &error)) {
    lwit_io::FrameData data;
    for (int i = 0; i < static_cast<int>(ep.frames.size()); ++i) {
      if (!lwit_io::load_frame(ep, i, &data, &error)) break;
    }
  }
  CHECK(!error.empty());
  CHECK(error.find('\n') == std::string::npos);
  return error;
}

void write_detections(const TempDir& dir, const std::string& prefix, int64_t n, bool masks,
                      int64_t label = 5) {
  std::string error;
  std::vector<float> features(static_cast<std::size_t>(n) * 1024, 0.25f), scores(static_cast<std::size_t>(n), 0.9f),
      boxes(static_cast<std::size_t>(n) * 4, 10.f);
  std::vector<int64_t> labels(static_cast<std::size_t>(n), label);
  REQUIRE(lwit_io::write_npy(dir / (prefix + ".features.npy"), lwit_io::NpyDType::kF32, {n, 1024}, features.data(), &error));
  REQUIRE(lwit_io::write_npy(dir / (prefix + ".scores.npy"), lwit_io::NpyDType::kF32, {n}, scores.data(), &error));
  REQUIRE(lwit_io::write_npy(dir / (prefix + ".labels.npy"), lwit_io::NpyDType::kI64, {n}, labels.data(), &error));
  REQUIRE(lwit_io::write_npy(dir / (prefix + ".boxes.npy"), lwit_io::NpyDType::kF32, {n, 4}, boxes.data(), &error));
  if (masks) {
    std::vector<float> m(static_cast<std::size_t>(n) * 300 * 300, 0.75f);
    REQUIRE(lwit_io::write_npy(dir / (prefix + ".masks.npy"), lwit_io::NpyDType::kF32, {n, 300, 300}, m.data(), &error));
  }
}

std::string detections_frame() {
  std::string f = "{\"detections\": {";
  for (int k = 0; k < 5; ++k) f += std::string(k ? ", " : "") + "\"" + kViews[k] + "\": \"det_" + kViews[k] + "\"";
  return f + "}}";
}

}  // namespace

TEST_CASE("images: PNG round trip, and refusals naming the file") {
  TempDir dir;
  lwit_io::Image img;
  img.width = 300;
  img.height = 300;
  img.channels = 3;
  img.pixels.resize(300 * 300 * 3);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<uint8_t>(i * 7);
  std::string error;
  REQUIRE(lwit_io::write_png(dir / "a.png", img, &error));
  lwit_io::Image back;
  REQUIRE(lwit_io::load_frame_image(dir / "a.png", &back, &error));
  CHECK(back.pixels == img.pixels);

  write_image(dir / "small.png", 200, 300, 3);
  CHECK_FALSE(lwit_io::load_frame_image(dir / "small.png", &back, &error));
  CHECK(error == dir / "small.png" + ": image is 200x300, expected 300x300");
  write_image(dir / "gray.png", 300, 300, 1);
  CHECK_FALSE(lwit_io::load_frame_image(dir / "gray.png", &back, &error));
  CHECK(error.find("grayscale (1 channels), expected RGB") != std::string::npos);
  write_text(dir / "junk.png", "this is not an image");
  CHECK_FALSE(lwit_io::load_frame_image(dir / "junk.png", &back, &error));
  CHECK(error.find(dir / "junk.png" + ": not a readable image") == 0);
  CHECK_FALSE(lwit_io::load_frame_image(dir / "none.png", &back, &error));
  CHECK(error == dir / "none.png" + ": cannot open: No such file or directory");
}

// Fuzz findings (fuzz/fuzz_image.cpp): stb_image's PNM header parser overflows a signed int
// on a long number (UB), and a small PNG that declares 18000 x 18000 was decoded in full
// (about 1 GB) before the frame size check. Only PNG and JPEG reach a decoder now, and the
// size is checked from the header first.
TEST_CASE("images: other formats are refused by signature, the size before decoding") {
  TempDir dir;
  lwit_io::Image back;
  std::string error;
  write_text(dir / "pnm.png", std::string("P6\t1\t\t\t\t4444461111111\t1\t\t", 25));
  CHECK_FALSE(lwit_io::load_frame_image(dir / "pnm.png", &back, &error));
  CHECK(error == dir / "pnm.png" + ": not a readable image (not a PNG or JPEG file)");
  write_text(dir / "gif.png", "GIF89a");
  CHECK_FALSE(lwit_io::load_frame_image(dir / "gif.png", &back, &error));
  CHECK(error == dir / "gif.png" + ": not a readable image (not a PNG or JPEG file)");

  // A 300 x 1 PNG whose IHDR then says 18000 x 18000 (stb_image does not check CRCs).
  write_image(dir / "bomb.png", 300, 1, 3);
  std::FILE* f = std::fopen((dir / "bomb.png").c_str(), "r+b");
  REQUIRE(f != nullptr);
  const unsigned char size[8] = {0, 0, 0x46, 0x50, 0, 0, 0x46, 0x50};  // 18000, 18000 big-endian
  REQUIRE(std::fseek(f, 16, SEEK_SET) == 0);
  REQUIRE(std::fwrite(size, 1, sizeof(size), f) == sizeof(size));
  REQUIRE(std::fclose(f) == 0);
  CHECK_FALSE(lwit_io::load_frame_image(dir / "bomb.png", &back, &error));
  CHECK(error == dir / "bomb.png" + ": image is 18000x18000, expected 300x300");
  CHECK(back.pixels.empty());

  // A 300 x 300 JPEG whose DHT segment declares 300+ codes in one table: Debian's stb_image
  // writes past its 257-entry size list on it. Also the same before SOF, where stb_image's
  // header scan (stbi_info) already builds the table, and in a table that the end of the
  // file cuts short (stb_image reads the rest as 0).
  for (const char* name : {"jpeg_dht_over_256_codes.jpg", "jpeg_dht_over_256_codes_before_sof.jpg",
                           "jpeg_dht_over_256_codes_at_end.jpg"}) {
    const std::string dht = std::string(LWIT_SOURCE_DIR "/fuzz/regressions/fuzz_image/") + name;
    CAPTURE(dht);
    CHECK_FALSE(lwit_io::load_frame_image(dht, &back, &error));
    CHECK(error == dht + ": not a readable image (a JPEG Huffman table has more than 256 codes)");
  }

  // A progressive JPEG whose AC scan selects a Huffman table that no DHT defined: stb_image
  // decodes it with its uninitialised table (an index out of bounds, UBSan). Valid baseline
  // and progressive JPEGs (tests/agent/data, PIL quality 30) still load.
  const std::string undefined = LWIT_SOURCE_DIR "/fuzz/regressions/fuzz_image/jpeg_scan_undefined_huffman_table.jpg";
  CHECK_FALSE(lwit_io::load_frame_image(undefined, &back, &error));
  CHECK(error == undefined + ": not a readable image (a JPEG scan uses a Huffman table the file does not define)");
  for (const char* name : {"gradient_baseline.jpg", "gradient_progressive.jpg"}) {
    const std::string jpeg = std::string(LWIT_SOURCE_DIR "/tests/agent/data/") + name;
    CAPTURE(jpeg);
    CHECK_MESSAGE(lwit_io::load_frame_image(jpeg, &back, &error), error);
    CHECK(back.width == 300);
    CHECK(back.height == 300);
    // PIL's gradient (x, y, x + y mod 256) within JPEG's loss at quality 30.
    double err = 0;
    for (int y = 0; y < 300; ++y) {
      for (int x = 0; x < 300; ++x) {
        const uint8_t* p = &back.pixels[(std::size_t(y) * 300 + x) * 3];
        err += std::abs(p[0] - x % 256) + std::abs(p[1] - y % 256) + std::abs(p[2] - (x + y) % 256);
      }
    }
    MESSAGE(std::string(name) << ": mean abs difference from the gradient " << err / (300.0 * 300 * 3));
    CHECK(err / (300.0 * 300 * 3) < 16);
  }

  // An unknown critical PNG chunk, whose type bytes stb_image's reason would quote: the
  // chunk walk (check_png_bounds) refuses the file first, in one printable line.
  const std::string chunk = LWIT_SOURCE_DIR "/fuzz/regressions/fuzz_image/png_chunk_type_in_message.png";
  CHECK_FALSE(lwit_io::load_frame_image(chunk, &back, &error));
  CHECK(error == chunk + ": truncated PNG chunk");
}

TEST_CASE("mapped file: maps contents read-only, clean errors") {
  TempDir dir;
  write_text(dir / "w.bin", "0123456789");
  lwit_io::MappedFile f;
  std::string error;
  REQUIRE(f.open(dir / "w.bin", &error));
  CHECK(f.size() == 10);
  CHECK(std::memcmp(f.data(), "0123456789", 10) == 0);
  CHECK(reinterpret_cast<uintptr_t>(f.data()) % 64 == 0);
  CHECK_FALSE(f.open(dir / "nope.bin", &error));
  CHECK(error.find("nope.bin: cannot open: No such file") != std::string::npos);
  CHECK(f.data() == nullptr);
  write_text(dir / "empty.bin", "");
  CHECK_FALSE(f.open(dir / "empty.bin", &error));
  CHECK(error == dir / "empty.bin" + ": file is empty");
  CHECK_FALSE(f.open(dir.path, &error));
  CHECK(error == dir.path + ": not a regular file (a directory)");
}

TEST_CASE("a good image episode loads") {
  TempDir dir;
  write_views(dir);
  write_text(dir / "episode.json", episode_json(image_frame() + ", " + image_frame()));
  lwit_io::Episode ep;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_episode(dir.path, &ep, &error), error);
  CHECK(ep.goal == "Put an apple on the table.");
  CHECK(ep.instructions.size() == 2);
  REQUIRE(ep.frames.size() == 2);
  CHECK(ep.frames[1].image[lwit::kUp] == dir / "up.png");
  CHECK(ep.frames[0].expert_action == "MoveAhead_25");
  lwit_io::FrameData data;
  REQUIRE_MESSAGE(lwit_io::load_frame(ep, 1, &data, &error), error);
  CHECK(data.has_image[lwit::kDown]);
  CHECK(data.images[lwit::kDown].pixels.size() == 300 * 300 * 3);
  CHECK_FALSE(data.has_detections);
}

TEST_CASE("the committed example episodes load") {
  for (const char* name : {"pick_and_place_apple", "heat_potato", "look_at_book_in_light", "clean_plate"}) {
    lwit_io::Episode ep;
    std::string error;
    REQUIRE_MESSAGE(lwit_io::read_episode(std::string(LWIT_SOURCE_DIR) + "/examples/episodes/" + name, &ep, &error), error);
    CHECK(ep.frames.size() >= 4);
    lwit_io::FrameData data;
    for (int i = 0; i < static_cast<int>(ep.frames.size()); ++i) {
      REQUIRE_MESSAGE(lwit_io::load_frame(ep, i, &data, &error), error);
    }
  }
}

TEST_CASE("episode directory errors") {
  TempDir dir;
  write_views(dir);
  const std::string ej = dir / "episode.json";

  SUBCASE("no directory, no episode.json") {
    lwit_io::Episode ep;
    std::string error;
    CHECK_FALSE(lwit_io::read_episode(dir / "nope", &ep, &error));
    CHECK(error == dir / "nope" + ": episode directory not found");
    CHECK(episode_error(dir) == ej + ": not found (an episode directory holds episode.json)");
  }
  SUBCASE("malformed JSON gives line:column") {
    write_text(ej, "{\"goal\": \"x\",\n \"instructions\": [\"a\" \"b\"]}");
    CHECK(episode_error(dir) == ej + ":2:23: expected ',' or ']' in the array");
  }
  SUBCASE("wrong types and missing keys") {
    write_text(ej, "{\"goal\": 3, \"instructions\": [], \"frames\": []}");
    CHECK(episode_error(dir) == ej + ": goal must be a string, found a number at line 1, column 10");
    write_text(ej, "{\"goal\": \"g\", \"frames\": []}");
    CHECK(episode_error(dir) == ej + ": missing \"instructions\"");
    write_text(ej, "{\"goal\": \"g\", \"instructions\": [\"a\", 1], \"frames\": []}");
    CHECK(episode_error(dir).find("instructions[1] must be a string") != std::string::npos);
    write_text(ej, "{\"goal\": \"g\", \"instructions\": [], \"frames\": [], \"extra\": 1}");
    CHECK(episode_error(dir) == ej + ": unknown key 'extra' (expected goal, instructions, frames)");
    write_text(ej, "[]");
    CHECK(episode_error(dir).find("top level must be an object") != std::string::npos);
  }
  SUBCASE("unknown and missing view names") {
    std::string f = image_frame();
    f.insert(1, "\"front\": \"center.png\", ");
    write_text(ej, episode_json(f));
    CHECK(episode_error(dir) == ej + ": frames[0]: unknown view name 'front' (expected center, "
                                     "left, right, up, down, expert_action or detections)");
    write_text(ej, episode_json("{\"center\": \"center.png\", \"left\": \"left.png\"}"));
    CHECK(episode_error(dir) == ej + ": frames[0] lacks the view 'right'");
    write_text(ej, episode_json("{\"detections\": {\"centre\": \"d\"}}"));
    CHECK(episode_error(dir).find("frames[0].detections: unknown view name 'centre'") != std::string::npos);
  }
  SUBCASE("a path with a control character is refused (it would break the message line)") {
    std::string f = image_frame();
    const std::string center = "\"center\": \"center.png\"";
    f.replace(f.find(center), center.size(), "\"center\": \"cen\\nter.png\"");
    write_text(ej, episode_json(f));
    CHECK(episode_error(dir) == ej + ": frames[0].center 'cen\\nter.png' holds a control character");
    write_text(ej, episode_json("{\"detections\": {\"center\": \"d\\u007f\"}}"));
    CHECK(episode_error(dir) == ej + ": frames[0].detections.center 'd\\x7f' holds a control character");
    // fuzz_episode's input: a newline in a detections prefix.
    std::vector<uint8_t> fuzzed;
    std::string error;
    REQUIRE(lwit_io::read_file(LWIT_SOURCE_DIR "/fuzz/regressions/fuzz_episode/newline_in_detections_prefix.json",
                               &fuzzed, &error));
    REQUIRE(lwit_io::write_file(ej, fuzzed.data(), fuzzed.size(), &error));
    CHECK(episode_error(dir) == ej + ": frames[0].detections.center 'sparse_f000_c\\nter' holds a control character");
  }
  SUBCASE("missing, unreadable and wrong-size images") {
    write_text(ej, episode_json(image_frame() + ", " + image_frame()));
    std::remove((dir / "left.png").c_str());
    CHECK(episode_error(dir) == "frames[0].left: " + dir / "left.png" + ": cannot open: No such file or directory");
    write_text(dir / "left.png", "garbage");
    CHECK(episode_error(dir).find("frames[0].left: " + dir / "left.png" + ": not a readable image") == 0);
    write_image(dir / "left.png", 300, 299, 3);
    CHECK(episode_error(dir) == "frames[0].left: " + dir / "left.png" + ": image is 300x299, expected 300x300");
    write_image(dir / "left.png", 300, 300, 4);
    CHECK(episode_error(dir).find("RGBA (4 channels), expected RGB") != std::string::npos);
  }
}

TEST_CASE("bring-your-own detections: good and bad .npy sets") {
  TempDir dir;
  const std::string ej = dir / "episode.json";
  for (int k = 0; k < 5; ++k) write_detections(dir, std::string("det_") + kViews[k], k == 0 ? 3 : k, k == 0);
  write_text(ej, episode_json(detections_frame()));
  lwit_io::Episode ep;
  std::string error;
  REQUIRE_MESSAGE(lwit_io::read_episode(dir.path, &ep, &error), error);
  lwit_io::FrameData data;
  REQUIRE_MESSAGE(lwit_io::load_frame(ep, 0, &data, &error), error);
  REQUIRE(data.has_detections);
  CHECK(data.detections[0].count == 3);
  CHECK(data.detections[4].count == 4);
  CHECK(data.detections[0].labels[2] == 5);
  CHECK(data.detections[0].features[2][1023] == 0.25f);
  CHECK(data.detections[0].proposal[0] == -1);
  CHECK(data.has_center_masks);
  CHECK(data.center_masks.size() == 3u * 300 * 300);

  SUBCASE("zero detections are fine") {
    write_detections(dir, "det_left", 0, false);
    CHECK(lwit_io::load_frame(ep, 0, &data, &error));
    CHECK(data.detections[1].count == 0);
  }
  SUBCASE("more than N") {
    write_detections(dir, "det_left", 33, false);
    CHECK(episode_error(dir) == "frames[0].detections.left: " + dir / "det_left.scores.npy" +
                                    ": 33 detections, at most 32");
  }
  SUBCASE("shapes that disagree") {
    std::vector<float> f(2 * 1000);
    REQUIRE(lwit_io::write_npy(dir / "det_up.features.npy", lwit_io::NpyDType::kF32, {2, 1000}, f.data(), &error));
    CHECK(episode_error(dir) == "frames[0].detections.up: " + dir / "det_up.features.npy" +
                                    ": shape (2, 1000), expected (3, 1024)");
  }
  SUBCASE("wrong dtype, label range, missing file, bad masks") {
    std::vector<int32_t> s(3);
    REQUIRE(lwit_io::write_npy(dir / "det_up.scores.npy", lwit_io::NpyDType::kI32, {3}, s.data(), &error));
    CHECK(episode_error(dir).find("det_up.scores.npy: dtype int32, expected float32") != std::string::npos);
    write_detections(dir, "det_up", 3, false, 119);
    CHECK(episode_error(dir).find("det_up.labels.npy: label 119 at row 0 is outside 1..118") != std::string::npos);
    write_detections(dir, "det_up", 3, false);
    std::remove((dir / "det_down.boxes.npy").c_str());
    CHECK(episode_error(dir).find("det_down.boxes.npy: cannot open") != std::string::npos);
    write_detections(dir, "det_down", 3, false);
    std::vector<float> m(3 * 10 * 10);
    REQUIRE(lwit_io::write_npy(dir / "det_center.masks.npy", lwit_io::NpyDType::kF32, {3, 10, 10}, m.data(), &error));
    CHECK(episode_error(dir).find("det_center.masks.npy: shape (3, 10, 10), expected (3, 300, 300)") != std::string::npos);
  }
  SUBCASE("a corrupt .npy") {
    write_text(dir / "det_right.labels.npy", "\x93NUMPY\x01");
    CHECK(episode_error(dir).find("det_right.labels.npy: truncated header") != std::string::npos);
  }
}

TEST_CASE("overlay and mask pictures") {
  lwit_io::Image center;
  center.width = 300;
  center.height = 300;
  center.channels = 3;
  center.pixels.assign(300 * 300 * 3, 100);
  std::vector<uint8_t> mask(300 * 300, 0);
  for (int y = 100; y < 150; ++y) {
    for (int x = 120; x < 180; ++x) mask[static_cast<std::size_t>(y) * 300 + x] = 1;
  }
  const float box[4] = {110.f, 90.f, 190.f, 160.f};
  const lwit_io::Image o = lwit_io::overlay_picture(center, mask.data(), box, "t=3 PickupObject Apple 0.91");
  auto px = [&](int x, int y) { return &o.pixels[(static_cast<std::size_t>(y) * 300 + x) * 3]; };
  CHECK(o.width == 300);
  CHECK(o.channels == 3);
  CHECK(px(150, 125)[0] == (100 * 2 + 255 * 3) / 5);  // tinted inside the mask
  CHECK(px(150, 125)[1] == (100 * 2 + 40 * 3) / 5);
  CHECK(px(50, 250)[0] == 100);                        // untouched outside
  CHECK(px(150, 90)[0] == 255);                         // yellow box edge
  CHECK(px(150, 90)[2] == 0);
  CHECK(px(110, 120)[1] == 230);
  int white = 0;  // the caption band: black with white text
  for (int y = 0; y < 18; ++y) {
    for (int x = 0; x < 300; ++x) white += px(x, y)[0] == 255 && px(x, y)[1] == 255;
  }
  CHECK(white > 50);
  CHECK(px(299, 17)[0] == 0);
  const lwit_io::Image m = lwit_io::mask_picture(mask.data(), 300, 300);
  CHECK(m.channels == 1);
  CHECK(m.pixels[125 * 300 + 150] == 255);
  CHECK(m.pixels[10] == 0);
  // No mask: box and caption only; a box partly outside the frame is clamped.
  const float outside[4] = {-20.f, 280.f, 320.f, 330.f};
  const lwit_io::Image b = lwit_io::overlay_picture(center, nullptr, outside, "");
  CHECK(b.pixels[(125 * 300 + 150) * 3] == 100);
  CHECK(b.pixels[(280 * 300 + 150) * 3 + 2] == 0);   // top edge drawn, the rest off-frame
  // Huge, infinite and NaN coordinates are clamped (they were float-to-int overflows).
  const float huge[4] = {-3e38f, std::nanf(""), INFINITY, 3e38f};
  const lwit_io::Image h = lwit_io::overlay_picture(center, nullptr, huge, "");
  CHECK(h.pixels.size() == center.pixels.size());
  CHECK(h.pixels[(150 * 300 + 150) * 3] == 100);  // every edge is off the frame
}
