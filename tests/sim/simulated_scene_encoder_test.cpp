#include "sim/simulated_scene_encoder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "fmloc/core.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

float dot(const Matrix& a, int i, const Matrix& b, int j) {
  float s = 0;
  for (int k = 0; k < a.cols; ++k) s += a.row(i)[k] * b.row(j)[k];
  return s;
}

// The simulator knows its frames by name alone.
Frame named(const std::string& name) {
  Frame frame;
  frame.name = name;
  return frame;
}

std::vector<Frame> frames_of(const std::vector<SimFrame>& run) {
  std::vector<Frame> frames;
  for (const SimFrame& f : run) frames.push_back(named(f.name));
  return frames;
}

std::vector<std::string> room_names(const SyntheticWorld& world) {
  std::vector<std::string> names;
  for (const Room& r : world.rooms()) names.push_back(r.name);
  return names;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string field; std::getline(in, field, sep);) fields.push_back(field);
  return fields;
}

std::vector<std::string> lines_of(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

class SimulatedSceneEncoderTest : public ::testing::Test {
 protected:
  const SyntheticWorld world = SyntheticWorld::office_floor();
  SimulatedSceneEncoder encoder{world};
};

TEST_F(SimulatedSceneEncoderTest, ImageDotLabelTextIsTheSensorCosineInBothRuns) {
  const SimulatedVisionLanguageSensor sensor(world);
  const Matrix labels = encoder.encode_labels(world.labels(), "a photo of a {}");
  ASSERT_EQ(labels.rows, static_cast<int>(world.labels().size()));
  ASSERT_EQ(labels.cols, encoder.embedding_dim());
  EXPECT_EQ(encoder.embedding_dim(), static_cast<int>(world.labels().size() + world.rooms().size()) + 64);
  for (const bool query_run : {false, true}) {
    const std::vector<SimFrame>& run = query_run ? world.query_run() : world.reference_run();
    const std::vector<Frame> frames = frames_of(run);
    const Matrix images = encoder.encode_frames(image_inputs(frames));
    ASSERT_EQ(images.rows, static_cast<int>(run.size()));
    for (int f = 0; f < images.rows; f += 7) {
      const std::vector<float> expected = sensor.cosines(run[static_cast<std::size_t>(f)], query_run);
      for (int l = 0; l < labels.rows; ++l) EXPECT_EQ(dot(images, f, labels, l), expected[static_cast<std::size_t>(l)]) << run[f].name;
    }
  }
}

TEST_F(SimulatedSceneEncoderTest, WithoutNoiseRoomAxesAddTheRoomGainOnlyInTheCamerasRoom) {
  SimulatedSceneEncoder exact(world, {.noise_sigma = 0});
  const std::size_t labels = world.labels().size(), rooms = world.rooms().size();
  const SimFrame& frame = world.reference_run()[10];
  const Frame frames[] = {named(frame.name)};
  const Matrix image = exact.encode_frames(image_inputs(frames));
  const float base = static_cast<float>(SensorOptions{}.base_cosine);
  for (std::size_t r = 0; r < rooms; ++r) {
    const bool here = world.rooms()[r].name == frame.room;
    EXPECT_FLOAT_EQ(image.row(0)[labels + r], base + (here ? static_cast<float>(SensorOptions{}.room_gain) : 0.0f))
        << world.rooms()[r].name;
  }
  for (int h = 0; h < SimulatedSceneEncoder::hashed_dims; ++h) EXPECT_FLOAT_EQ(image.row(0)[labels + rooms + h], base);
}

TEST_F(SimulatedSceneEncoderTest, RoomTextsLieNearTheirOwnLandmarksAndAwayFromOtherRooms) {
  const std::vector<std::string> rooms = room_names(world);
  const Matrix room_texts = encoder.encode_labels(rooms, "a photo of a {}");
  const Matrix label_texts = encoder.encode_labels(world.labels(), "a photo of a {}");
  for (int r = 0; r < room_texts.rows; ++r) {
    EXPECT_NEAR(dot(room_texts, r, room_texts, r), 1.0f, 1e-6f) << rooms[r];
    for (int s = 0; s < room_texts.rows; ++s) {
      if (s == r) continue;
      EXPECT_NEAR(dot(room_texts, r, room_texts, s), 0.0f, 1e-6f) << rooms[r] << " vs " << rooms[s];
    }
    int own = 0;
    for (const WorldObject& o : world.objects()) {
      if (o.kind != ObjectKind::StaticUnique) continue;
      const int l = static_cast<int>(std::ranges::find(world.labels(), o.label) - world.labels().begin());
      const float similarity = dot(room_texts, r, label_texts, l);
      if (world.room_at(o.position[0], o.position[1]) == rooms[r]) {
        EXPECT_GT(similarity, 0.05f) << rooms[r] << " / " << o.label;
        ++own;
      } else {
        EXPECT_NEAR(similarity, 0.0f, 1e-6f) << rooms[r] << " / " << o.label;
      }
    }
    EXPECT_GE(own, 3) << rooms[r];
  }
  // Labels found in several rooms belong to none of them.
  const int chair = static_cast<int>(std::ranges::find(world.labels(), "chair") - world.labels().begin());
  for (int r = 0; r < room_texts.rows; ++r) EXPECT_EQ(dot(room_texts, r, label_texts, chair), 0.0f) << rooms[r];
}

TEST_F(SimulatedSceneEncoderTest, TheCamerasRoomScoresHighestAmongTheRoomNamesInMostFrames) {
  const Matrix room_texts = encoder.encode_labels(room_names(world), "a photo of a {}");
  for (const bool query_run : {false, true}) {
    const std::vector<SimFrame>& run = query_run ? world.query_run() : world.reference_run();
    const Matrix images = encoder.encode_frames(image_inputs(frames_of(run)));
    int correct = 0;
    for (int f = 0; f < images.rows; ++f) {
      int best = 0;
      for (int r = 1; r < room_texts.rows; ++r)
        if (dot(images, f, room_texts, r) > dot(images, f, room_texts, best)) best = r;
      correct += world.rooms()[static_cast<std::size_t>(best)].name == run[static_cast<std::size_t>(f)].room;
    }
    const double share = static_cast<double>(correct) / images.rows;
    RecordProperty(query_run ? "query_room_detection" : "reference_room_detection", std::to_string(share));
    EXPECT_GE(share, 0.8) << (query_run ? "query" : "reference") << " run";
    EXPECT_LT(share, 1.0) << (query_run ? "query" : "reference") << " run: room detection should not be perfect";
  }
}

TEST_F(SimulatedSceneEncoderTest, OtherTextsGetAStableHashedAxisAndScoreTheBaseCosine) {
  const std::vector<std::string> texts = {"bathroom", "library", "spaceship", "Chair"};
  const Matrix a = encoder.encode_labels(texts, "a photo of a {}");
  const Matrix b = SimulatedSceneEncoder(world).encode_labels(texts, "{}");  // another encoder, another template
  EXPECT_EQ(a.data, b.data);
  const int hashed_start = encoder.embedding_dim() - SimulatedSceneEncoder::hashed_dims;
  for (int t = 0; t < a.rows; ++t) {
    const float* row = a.row(t);
    EXPECT_EQ(std::count(row, row + a.cols, 1.0f), 1) << texts[t];
    EXPECT_EQ(std::count(row, row + a.cols, 0.0f), a.cols - 1) << texts[t];
    EXPECT_GE(std::find(row, row + a.cols, 1.0f) - row, hashed_start) << texts[t];
  }
  const Matrix images = encoder.encode_frames(image_inputs(frames_of(world.reference_run())));
  const double base = SensorOptions{}.base_cosine, sigma = SensorOptions{}.noise_sigma;
  for (int f = 0; f < images.rows; f += 5)
    for (int t = 0; t < a.rows; ++t) EXPECT_NEAR(dot(images, f, a, t), base, 5 * sigma) << texts[t];
  EXPECT_EQ(encoder.encode_labels({}, "{}").rows, 0);
}

TEST_F(SimulatedSceneEncoderTest, AFrameNotInTheWorldIsAnErrorNamingIt) {
  const Frame frames[] = {named("ref_0000.png"), named("x.png")};
  EXPECT_NE(test::error_of([&] { encoder.encode_frames(image_inputs(frames)); })
                .find("'x.png' is not a frame of the synthetic world synthetic:office-floor"),
            std::string::npos);
  EXPECT_FALSE(encoder.reads_image_files());
  EXPECT_EQ(encoder.logit_scale_exp(), 100.0f);
}

TEST_F(SimulatedSceneEncoderTest, IdentityPinsWorldAndSensorOptions) {
  const std::string id = encoder.identity();
  EXPECT_EQ(id.rfind("synthetic:office-floor world=", 0), 0u) << id;
  EXPECT_NE(id.find("sensor-seed=11"), std::string::npos) << id;
  EXPECT_NE(id.find("fov=60"), std::string::npos) << id;
  EXPECT_EQ(SimulatedSceneEncoder(SyntheticWorld::office_floor()).identity(), id);
  EXPECT_NE(SimulatedSceneEncoder(SyntheticWorld::office_floor(8)).identity(), id);
  EXPECT_NE(SimulatedSceneEncoder(world, {.seed = 12}).identity(), id);
  EXPECT_NE(SimulatedSceneEncoder(world, {.room_gain = 0.1}).identity(), id);
}

TEST(SimulatedSceneEncoderFactory, BuildsTheOfficeFloorAndRefusesOtherNames) {
  const auto encoder = make_simulated_scene_encoder(kSyntheticModel);
  EXPECT_EQ(encoder->identity(), SimulatedSceneEncoder(SyntheticWorld::office_floor(7)).identity());
  EXPECT_NE(make_simulated_scene_encoder(kSyntheticModel, {.seed = 3})->identity(), encoder->identity());
  const std::string unknown = test::error_of([] { make_simulated_scene_encoder("synthetic:house"); });
  EXPECT_NE(unknown.find("'synthetic:house'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("synthetic:office-floor"), std::string::npos) << unknown;
  EXPECT_NE(test::error_of([] { make_simulated_scene_encoder("clip-vit-base-patch32"); }).find("not a synthetic model"),
            std::string::npos);
  EXPECT_THROW(make_simulated_scene_encoder(kSyntheticModel, {.room_gain = -1}), Error);
}

TEST(SimulatedSceneEncoderSequences, WritesBothRunsAsPosesCsvWithRoomsAndNoImages) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  const test::TempDir dir;
  write_synthetic_sequences(world, dir.path() / "synthetic");
  for (const bool query_run : {false, true}) {
    const std::vector<SimFrame>& run = query_run ? world.query_run() : world.reference_run();
    const std::filesystem::path folder = dir.path() / "synthetic" / (query_run ? "query" : "reference");
    const std::vector<std::string> lines = lines_of(folder / "poses.csv");
    ASSERT_EQ(lines.size(), run.size() + 1) << folder;
    EXPECT_EQ(run.size(), query_run ? 100u : 200u);
    EXPECT_EQ(lines[0], "image,tx,ty,tz,qx,qy,qz,qw,room");
    for (std::size_t i = 0; i < run.size(); ++i) {
      const std::vector<std::string> fields = split(lines[i + 1], ',');
      ASSERT_EQ(fields.size(), 9u) << lines[i + 1];
      EXPECT_EQ(fields[0], run[i].name);
      for (int k = 0; k < 3; ++k) EXPECT_EQ(std::stod(fields[1 + k]), run[i].t[k]) << lines[i + 1];
      for (int k = 0; k < 4; ++k) EXPECT_EQ(std::stod(fields[4 + k]), run[i].q[k]) << lines[i + 1];
      EXPECT_EQ(fields[8], run[i].room);
      EXPECT_FALSE(run[i].room.empty());
    }
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(folder), std::filesystem::directory_iterator()), 1) << folder;
  }
}

}  // namespace
}  // namespace fmloc
