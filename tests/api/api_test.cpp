// The public API (include/fmloc/*.hpp): what a robot program calls.
#include "fmloc/fmloc.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sys/stat.h>

#include <cmath>
#include <map>
#include <thread>

#include "api/internal.hpp"
#include "fmloc/core.hpp"
#include "sim/synthetic.hpp"
#include "image/decode.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;

fs::path photo(const std::string& name) { return test::clip_testdata() / "images" / name; }

class Api : public testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_ / "ref");
    for (const char* image : {"pillow_flower.jpg", "pillow_hopper.jpg", "vpr_q1.jpg"})
      test::copy_file(photo(image), dir_ / "ref" / image);
    test::write_bytes(dir_ / "ref" / "poses.csv",
                      "image,tx,ty,tz,qx,qy,qz,qw\npillow_flower.jpg,0,0,0,0,0,0,1\npillow_hopper.jpg,1,0,0,0,0,0,1\n"
                      "vpr_q1.jpg,2,0,0,0,0,0,1\n");
    int calls = 0;
    build_map(dir_ / "ref", map_file(), {.model = model(), .on_progress = [&](const Progress& p) {
                                           ++calls;
                                           EXPECT_EQ(p.step, Progress::Step::Build);
                                           EXPECT_LE(p.done, p.total);
                                           return true;
                                         }});
    EXPECT_GE(calls, 1);
  }
  fs::path map_file() const { return dir_ / "map.fmloc"; }
  static std::string model() { return (test::clip_testdata() / "tiny-a").string(); }
  static fs::path query() { return photo("pillow_hopper_gray.jpg"); }

  test::TempDir dir_;
};

TEST_F(Api, QueriesOfAMapOfImagesNeedTheirImageFiles) {
  const Map map = Map::open(map_file());
  EXPECT_EQ(read_queries(map, dir_ / "ref").frames.size(), 3u);
  fs::remove(dir_ / "ref" / "vpr_q1.jpg");
  EXPECT_THROW(read_queries(map, dir_ / "ref"), Error);
  EXPECT_THROW(read_queries(map, dir_ / "ref", {.require_image_files = false}), Error) << "the map decides";
}

TEST_F(Api, BuildsOpensAndLocalizes) {
  const Map map = Map::open(map_file());
  EXPECT_EQ(map.size(), 3u);
  EXPECT_EQ(map.labels().size(), 112u);
  EXPECT_EQ(map.frames()[1].name, "pillow_hopper.jpg");
  EXPECT_EQ(map.embeddings().rows, 3);
  const Localizer localizer(map, {.top_n = 2});
  const Localization where = localizer.localize(query());
  ASSERT_TRUE(where.known());
  ASSERT_EQ(where.matches.size(), 2u);
  EXPECT_EQ(where.matches[0].reference, "pillow_hopper.jpg");
  ASSERT_TRUE(where.matches[0].pose);
  EXPECT_EQ(where.matches[0].pose->t[0], 1.0);
  EXPECT_EQ(where.objects.size(), 5u);
  EXPECT_FALSE(where.room.empty());
  EXPECT_DOUBLE_EQ(where.matches[0].score, where.matches[0].object_score + where.matches[0].room_score);
  EXPECT_FALSE(Localizer(map, {.min_score = 1e9}).localize(query()).known());
  // The defaults are the command line's: five matches per frame (three references here).
  EXPECT_EQ(Localizer(map).localize(query()).matches.size(), 3u);
  EXPECT_STREQ(version(), FMLOC_VERSION_STRING);
}

// A frame from a file, from its encoded bytes, and from its pixels in memory in every pixel
// format: each gives the same localization, number for number.
TEST_F(Api, EveryKindOfFrameGivesTheSameResult) {
  const Map map = Map::open(map_file());
  const Localizer localizer(map, {.mode = MatchMode::Joint});
  const auto same = [](const Localization& a, const Localization& b) {
    ASSERT_EQ(a.room, b.room);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      EXPECT_EQ(a.objects[i].label, b.objects[i].label);
      EXPECT_EQ(a.objects[i].score, b.objects[i].score);
    }
    ASSERT_EQ(a.matches.size(), b.matches.size());
    for (std::size_t i = 0; i < a.matches.size(); ++i) {
      EXPECT_EQ(a.matches[i].reference, b.matches[i].reference);
      EXPECT_EQ(a.matches[i].score, b.matches[i].score);
      EXPECT_EQ(a.matches[i].object_score, b.matches[i].object_score);
    }
  };
  // RGB and BGR from a colour JPEG, GRAY8 from a grayscale JPEG, RGBA8 from an RGBA PNG.
  for (const char* name : {"pillow_hopper.jpg", "pillow_hopper_gray.jpg", "pillow_transparent_rgba.png"}) {
    SCOPED_TRACE(name);
    const Localization from_file = localizer.localize(photo(name));
    const std::string bytes = read_file(photo(name));
    const std::span<const std::uint8_t> encoded(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    same(from_file, localizer.localize(ImageInput::encoded(encoded, name)));
    const Image decoded = decode_image_file(photo(name));
    if (decoded.mode == ColorMode::RGB) {
      same(from_file, localizer.localize(ImageView{decoded.pixels.data(), decoded.width, decoded.height, 0, PixelFormat::RGB8}));
      // BGR rows with padding, as a cv::Mat region has them.
      const std::size_t stride = decoded.width * 3 + 8;
      std::vector<std::uint8_t> bgr(stride * decoded.height, 0xAB);
      for (int y = 0; y < decoded.height; ++y)
        for (int x = 0; x < decoded.width; ++x)
          for (int c = 0; c < 3; ++c) bgr[y * stride + 3 * x + c] = decoded.pixels[(y * decoded.width + x) * 3 + 2 - c];
      same(from_file, localizer.localize(ImageView{bgr.data(), decoded.width, decoded.height, stride, PixelFormat::BGR8}));
    } else if (decoded.mode == ColorMode::L) {
      same(from_file, localizer.localize(ImageView{decoded.pixels.data(), decoded.width, decoded.height, 0, PixelFormat::GRAY8}));
    } else {
      ASSERT_EQ(decoded.mode, ColorMode::RGBA);
      same(from_file, localizer.localize(ImageView{decoded.pixels.data(), decoded.width, decoded.height, 0, PixelFormat::RGBA8}));
    }
  }
  // A batch gives each frame's result, in order.
  const std::vector<ImageInput> batch = {photo("pillow_flower.jpg"), query()};
  const std::vector<Localization> both = localizer.localize(batch);
  ASSERT_EQ(both.size(), 2u);
  same(both[0], localizer.localize(photo("pillow_flower.jpg")));
  same(both[1], localizer.localize(query()));
}

// In-memory pixels are preprocessed bit for bit as the same pixels read from a PNG file: RGB8 as
// an RGB PNG, GRAY8 as a grayscale PNG, RGBA8 as an RGBA PNG (resized premultiplied).
TEST_F(Api, PixelsInMemoryArePreprocessedLikeThePngOfThem) {
  const ClipModel model = ClipModel::load(Api::model());
  const int s = model.geometry().image_size;
  const cv::Mat bgr = cv::imread(photo("pillow_hopper.jpg").string(), cv::IMREAD_COLOR);
  cv::Mat rgb, gray, rgba;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  cv::cvtColor(bgr, rgba, cv::COLOR_BGR2RGBA);
  for (int y = 0; y < rgba.rows; ++y)  // a varying alpha, so that premultiplication matters
    for (int x = 0; x < rgba.cols; ++x) rgba.at<cv::Vec4b>(y, x)[3] = static_cast<std::uint8_t>((x * 7 + y * 3) % 256);
  cv::Mat bgra;
  cv::cvtColor(rgba, bgra, cv::COLOR_RGBA2BGRA);
  struct Case {
    const char* name;
    const cv::Mat& png_pixels;  // as cv::imwrite takes them
    ImageView view;
  } cases[] = {
      {"rgb.png", bgr, {rgb.data, rgb.cols, rgb.rows, rgb.step, PixelFormat::RGB8}},
      {"bgr.png", bgr, {bgr.data, bgr.cols, bgr.rows, bgr.step, PixelFormat::BGR8}},
      {"gray.png", gray, {gray.data, gray.cols, gray.rows, gray.step, PixelFormat::GRAY8}},
      {"rgba.png", bgra, {rgba.data, rgba.cols, rgba.rows, rgba.step, PixelFormat::RGBA8}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path png = dir_ / c.name;
    ASSERT_TRUE(cv::imwrite(png.string(), c.png_pixels));
    std::vector<float> from_png(3 * s * s), from_view(3 * s * s);
    model.preprocess(png, from_png.data());
    model.preprocess(c.view, from_view.data());
    EXPECT_EQ(from_png, from_view);
  }
  EXPECT_NE(test::error_of([&] { std::vector<float> out(3 * s * s); model.preprocess(ImageView{}, out.data()); }).find("null"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              std::vector<float> out(3 * s * s);
              model.preprocess(ImageView{rgb.data, rgb.cols, rgb.rows, 5, PixelFormat::RGB8}, out.data());
            }).find("stride"),
            std::string::npos);
}

TEST_F(Api, OneLocalizerServesSeveralThreadsEachWithItsTrajectory) {
  const Map map = Map::open(map_file());
  const Localizer localizer(map, {.mode = MatchMode::Joint});
  const std::vector<ImageInput> frames = {query(), photo("pillow_flower.jpg"), photo("vpr_q3_portrait.jpg")};
  Trajectory serial(localizer);
  const std::vector<Localization> expected = serial.localize(frames);
  std::vector<std::thread> threads;
  std::vector<std::vector<Localization>> results(4);
  for (std::size_t t = 0; t < results.size(); ++t)
    threads.emplace_back([&, t] {
      Trajectory path(localizer);
      for (const ImageInput& frame : frames) results[t].push_back(path.localize(frame));
    });
  for (std::thread& t : threads) t.join();
  for (const std::vector<Localization>& r : results)
    for (std::size_t f = 0; f < frames.size(); ++f) {
      ASSERT_EQ(r[f].matches.size(), expected[f].matches.size());
      for (std::size_t m = 0; m < r[f].matches.size(); ++m) {
        EXPECT_EQ(r[f].matches[m].reference, expected[f].matches[m].reference);
        EXPECT_EQ(r[f].matches[m].score, expected[f].matches[m].score);
      }
    }
}

TEST_F(Api, SeveralThreadsFeedingOneTrajectoryTakeTurns) {
  // Four threads feed one filtered joint-mode path (the state most calls change: the belief, the
  // running S_pat maximum, the evidence): every frame is taken once, and the path stays whole.
  const Map map = Map::open(map_file());
  const Localizer localizer(map, {.mode = MatchMode::Joint});
  Trajectory shared(localizer, {.filter = SequenceFilter::Hmm});
  const std::vector<ImageInput> frames = {query(), photo("pillow_flower.jpg"), photo("vpr_q3_portrait.jpg")};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&] {
      for (const ImageInput& frame : frames) EXPECT_FALSE(shared.localize(frame).matches.empty());
      EXPECT_GE(shared.whole().size(), frames.size());
    });
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(shared.size(), 4 * frames.size());
  EXPECT_EQ(shared.whole().size(), 4 * frames.size());
}

// The sequence filter's transitions kept with the map (api/transitions_api.cpp): map build stores
// those of the default motion scale, a localizer uses them, a change of the map drops them, and a
// corrupt one is one clear error naming the map.
std::string default_transitions_key() { return transitions_key(*TrajectoryOptions{}.filter_motion_m); }

// A filtered path (forward and smoothed) of a few frames, as reference names and scores.
std::vector<std::pair<std::string, double>> filtered_path(const fs::path& map_file) {
  const Map map = Map::open(map_file);
  const Localizer localizer(map, {.top_n = 3});
  std::vector<std::pair<std::string, double>> out;
  for (const SequenceFilter filter : {SequenceFilter::Hmm, SequenceFilter::HmmSmooth}) {
    Trajectory path(localizer, {.filter = filter});
    for (const char* image : {"pillow_hopper_gray.jpg", "pillow_flower.jpg", "vpr_q3_portrait.jpg"}) path.localize(photo(image));
    for (const Localization& l : path.whole())
      for (const ReferenceMatch& m : l.matches) out.emplace_back(m.reference, m.score);
  }
  return out;
}

TEST_F(Api, StoredTransitionsAreTheGraphALocalizerComputes) {
  EXPECT_FALSE(MapStore::open(map_file(), MapStore::Mode::ReadOnly).has_derived(default_transitions_key()))
      << "a map of fewer than index.exact_below frames keeps none";
  // The build again (it finds every frame done) with a threshold the map passes: it stores them.
  build_map(dir_ / "ref", map_file(), {.model = model(), .index = {.exact_below = 3}});
  const MapStore store = MapStore::open(map_file(), MapStore::Mode::ReadOnly);
  const std::optional<std::vector<std::byte>> stored = store.derived(default_transitions_key());
  ASSERT_TRUE(stored);
  const std::vector<ReferencePlace> places = reference_places(store.frames());
  EXPECT_EQ(*stored, TransitionGraph::of_places(places, *TrajectoryOptions{}.filter_motion_m).bytes()) << "bit for bit";
  EXPECT_FALSE(store.derived(transitions_key(0.7))) << "one motion scale only";
}

TEST_F(Api, StoredTransitionsGiveTheFilterResultsOfTheComputedGraph) {
  index_map(map_file());  // the index and the transitions
  const auto with_stored = filtered_path(map_file());
  ASSERT_FALSE(with_stored.empty());
  {
    // A frame moved and moved back: the same frames, the stored graph gone.
    MapStore store = MapStore::open(map_file(), MapStore::Mode::ReadWrite);
    std::vector<MapFrame> frames;
    for (const StoredFrame& f : store.frames()) frames.push_back(f.frame);
    std::vector<MapFrame> moved = frames;
    moved[0].pose->t[1] += 1;
    store.sync_frames(moved);
    EXPECT_FALSE(store.derived(default_transitions_key())) << "a change of the map drops it";
    store.sync_frames(frames);
    ASSERT_FALSE(store.derived(default_transitions_key()));
  }
  EXPECT_EQ(filtered_path(map_file()), with_stored);
  {
    MapStore store = MapStore::open(map_file(), MapStore::Mode::ReadWrite);
    store_transitions(store);
    ASSERT_TRUE(store.derived(default_transitions_key()));
  }
  EXPECT_EQ(filtered_path(map_file()), with_stored);
}

TEST_F(Api, StoredTransitionsCorruptAreAnErrorNamingTheMap) {
  index_map(map_file());
  std::vector<std::byte> bytes = *MapStore::open(map_file(), MapStore::Mode::ReadOnly).derived(default_transitions_key());
  bytes.back() ^= std::byte{0x40};  // the last probability's exponent: the last row no longer sums to 1
  MapStore::open(map_file(), MapStore::Mode::ReadWrite).put_derived(default_transitions_key(), bytes);
  const Map map = Map::open(map_file());
  const Localizer localizer(map);
  EXPECT_NO_THROW(Trajectory(localizer, {.filter = SequenceFilter::Hmm, .filter_motion_m = 0.7})) << "another motion: computed";
  try {
    Trajectory path(localizer, {.filter = SequenceFilter::Hmm});
    ADD_FAILURE() << "a corrupt graph was used";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(map_file().string() + ": derived '" + default_transitions_key() + "': not a transition graph: row 2", 0), 0u)
        << e.what();
  }
}

TEST_F(Api, JointModeFollowsThePapersRule) {
  const Map map = Map::open(map_file());
  const Localizer semantic(map, {.top_n = 3});
  const Localizer local(map, {.top_n = 3, .mode = MatchMode::Local});
  const Localizer joint(map, {.top_n = 3, .mode = MatchMode::Joint});
  for (const fs::path& image : {query(), photo("pillow_flower.jpg"), photo("vpr_q3_portrait.jpg")}) {
    SCOPED_TRACE(image.filename().string());
    // Every reference is a candidate here (3 < local_candidates): S_sem and S_pat of each.
    std::map<std::string, double> s_sem, s_pat;
    for (const ReferenceMatch& m : semantic.localize(image).matches) s_sem[m.reference] = m.score;
    const std::vector<ReferenceMatch> by_local = local.localize(image).matches;
    for (const ReferenceMatch& m : by_local) s_pat[m.reference] = m.score;
    ASSERT_EQ(s_sem.size(), 3u);
    ASSERT_EQ(s_pat.size(), 3u);
    // On its own the frame is normalized by its own best local score.
    const double max = by_local.front().score;
    const auto fused = [&](const std::string& r) { return s_sem[r] + (max > 0 ? s_pat[r] / max : 0.0); };
    const std::string s = semantic.localize(image).matches.front().reference, p = by_local.front().reference;
    const std::string chosen = fused(s) > fused(p) ? s : p;
    const Localization j = joint.localize(image);
    ASSERT_EQ(j.matches.size(), 3u);
    EXPECT_EQ(j.matches[0].reference, chosen);
    for (const ReferenceMatch& m : j.matches) EXPECT_DOUBLE_EQ(m.score, fused(m.reference)) << m.reference;
  }
  // The gray copy of pillow_hopper.jpg: many inliers there, none elsewhere (the chance floor).
  const Localization hopper = local.localize(query());
  EXPECT_EQ(hopper.matches[0].reference, "pillow_hopper.jpg");
  EXPECT_GT(hopper.matches[0].score, 100);
  EXPECT_EQ(hopper.matches[1].score, 0);

  // CLIP-global ranks by the cosine of the image embeddings: the map's against the query's.
  const Localization global = Localizer(map, {.top_n = 3, .mode = MatchMode::ClipGlobal}).localize(query());
  const Matrix q = normalize_rows(ClipModel::load(Api::model()).encode_images(std::vector<fs::path>{query()}).embeds);
  const Matrix references = map.embeddings();
  const std::vector<Frame> frames = map.frames();
  for (const ReferenceMatch& m : global.matches) {
    const int r = static_cast<int>(std::ranges::find(frames, m.reference, &Frame::name) - frames.begin());
    double dot = 0, norm = 0;
    for (int c = 0; c < q.cols; ++c) dot += static_cast<double>(q.row(0)[c]) * references.row(r)[c];
    for (int c = 0; c < q.cols; ++c) norm += static_cast<double>(references.row(r)[c]) * references.row(r)[c];
    EXPECT_NEAR(m.score, dot / std::sqrt(norm), 1e-6) << m.reference;
  }
}

// scores(): the mode's score of every reference in map order, the numbers localize ranks by.
TEST_F(Api, ScoresAreWhatLocalizeRanksByForEveryReference) {
  const Map map = Map::open(map_file());
  const std::vector<Frame> frames = map.frames();
  const std::vector<ImageInput> two = {ImageInput(query()), ImageInput(photo("pillow_flower.jpg"))};
  for (const MatchMode mode : {MatchMode::Semantic, MatchMode::Local, MatchMode::Joint, MatchMode::ClipGlobal}) {
    const Localizer localizer(map, {.top_n = 3, .mode = mode});
    const Matrix scores = localizer.scores(two);
    ASSERT_EQ(scores.rows, 2);
    ASSERT_EQ(scores.cols, 3);
    for (int f = 0; f < 2; ++f)
      for (const ReferenceMatch& m : localizer.localize(two[f]).matches) {
        const auto r = std::ranges::find(frames, m.reference, &Frame::name) - frames.begin();
        EXPECT_FLOAT_EQ(scores.row(f)[r], static_cast<float>(m.score)) << m.reference;
      }
  }
}

// Joint along a trajectory: online each frame is normalized by the frames so far, whole() by all
// of them, which changes the choice once a later frame has a larger best local score.
TEST_F(Api, TrajectoryKeepsTheJointNormalizer) {
  const Map map = Map::open(map_file());
  const Localizer local(map, {.top_n = 3, .mode = MatchMode::Local});
  const Localizer semantic(map, {.top_n = 3});
  const Localizer joint(map, {.top_n = 3, .mode = MatchMode::Joint});
  const std::vector<ImageInput> frames = {query(), photo("pillow_flower.jpg")};
  Trajectory path(joint);
  const std::vector<Localization> online = path.localize(frames);
  const std::vector<Localization> whole = path.whole();
  EXPECT_EQ(path.size(), 2u);
  std::vector<double> best_local;
  for (const ImageInput& f : frames) best_local.push_back(local.localize(f).matches.front().score);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    std::map<std::string, double> s_sem, s_pat;
    for (const ReferenceMatch& m : semantic.localize(frames[f]).matches) s_sem[m.reference] = m.score;
    for (const ReferenceMatch& m : local.localize(frames[f]).matches) s_pat[m.reference] = m.score;
    const double online_max = *std::max_element(best_local.begin(), best_local.begin() + f + 1);
    const double whole_max = *std::max_element(best_local.begin(), best_local.end());
    for (const ReferenceMatch& m : online[f].matches)
      EXPECT_DOUBLE_EQ(m.score, s_sem[m.reference] + (online_max > 0 ? s_pat[m.reference] / online_max : 0));
    for (const ReferenceMatch& m : whole[f].matches)
      EXPECT_DOUBLE_EQ(m.score, s_sem[m.reference] + (whole_max > 0 ? s_pat[m.reference] / whole_max : 0));
  }
  // The later frame (a reference's own photo) has the larger best local score: only whole() sees it
  // when it scores the first.
  ASSERT_LT(best_local[0], best_local[1]);
  EXPECT_NE(online[0].matches[0].score, whole[0].matches[0].score);
}

// A build stopped through its progress callback throws Cancelled, keeps what it finished, and the
// same call resumes it to the map an uninterrupted build gives.
TEST_F(Api, AStoppedBuildResumes) {
  const fs::path map = dir_ / "stopped.fmloc";
  const MapBuildOptions stop_after_one_batch{.model = model(), .engine = {.batch_size = 1},
                                             .on_progress = [](const Progress& p) { return p.done < 1; }};
  EXPECT_THROW(build_map(dir_ / "ref", map, stop_after_one_batch), Cancelled);
  EXPECT_EQ(map_info(map).described, 1);
  EXPECT_THROW(Map::open(map), Error);  // unfinished
  const MapBuildSummary resumed = build_map(dir_ / "ref", map, {.model = model(), .engine = {.batch_size = 1}});
  EXPECT_EQ(resumed.encoded, 2);
  EXPECT_EQ(resumed.already_described, 1);
  const fs::path whole = dir_ / "whole.fmloc";
  build_map(dir_ / "ref", whole, {.model = model(), .engine = {.batch_size = 1}});
  export_map(map, dir_ / "stopped.csv");
  export_map(whole, dir_ / "whole.csv");
  EXPECT_EQ(read_file(dir_ / "stopped.csv"), read_file(dir_ / "whole.csv"));
}

// Localizing never writes the map: not in a read-only folder, not even its modification time.
TEST_F(Api, LocalizingLeavesTheMapFileAlone) {
  const fs::path folder = dir_ / "readonly";
  fs::create_directories(folder);
  fs::copy_file(map_file(), folder / "map.fmloc");
  const std::string bytes = read_file(folder / "map.fmloc");
  const auto modified = fs::last_write_time(folder / "map.fmloc");
  fs::permissions(folder / "map.fmloc", fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  {
    const Map map = Map::open(folder / "map.fmloc");
    const Localizer a(map, {.mode = MatchMode::Joint}), b(map);  // two localizers, one loaded map
    EXPECT_TRUE(a.localize(query()).known());
    EXPECT_TRUE(b.localize(query()).known());
  }
  fs::permissions(folder, fs::perms::owner_all);
  EXPECT_EQ(read_file(folder / "map.fmloc"), bytes);
  EXPECT_EQ(fs::last_write_time(folder / "map.fmloc"), modified);
  EXPECT_EQ(std::distance(fs::directory_iterator(folder), fs::directory_iterator()), 1);  // no journal left
}

TEST_F(Api, ErrorsNameTheOptionOrTheFile) {
  EXPECT_NE(test::error_of([&] { Map::open(dir_ / "missing.fmloc"); }).find("missing.fmloc"), std::string::npos);
  const Map map = Map::open(map_file());
  EXPECT_NE(test::error_of([&] { Localizer(map, {.landmarks = {"unicorn"}}); }).find("unicorn"), std::string::npos);
  EXPECT_EQ(test::error_of([&] { Localizer(map, {.top_n = 0}); }), "LocalizerOptions::top_n must be at least 1, not 0");
  EXPECT_EQ(test::error_of([&] { Localizer(map, {.local_candidates = -1}); }),
            "LocalizerOptions::local_candidates must be at least 1, not -1");
  EXPECT_EQ(test::error_of([&] { build_map(dir_ / "ref", dir_ / "x.fmloc", {.model = model(), .top_k = 0}); }),
            "MapBuildOptions::top_k must be at least 1, not 0");
  EXPECT_NE(test::error_of([&] { build_map(dir_ / "ref", dir_ / "x.fmloc", {.model = model(), .prompt = "no slot"}); })
                .find("MapBuildOptions::prompt: "),
            std::string::npos);
  EXPECT_EQ(test::error_of([&] {
              build_map(dir_ / "ref", dir_ / "x.fmloc", {.model = model(), .llm = {.url = "http://127.0.0.1:1"}});
            }),
            "MapBuildOptions::llm.model is required with MapBuildOptions::llm.url (the server's model)");
  EXPECT_NE(test::error_of([&] { build_map(dir_ / "ref", map_file(), {.model = model(), .theta = 0.5}); })
                .find("(MapBuildOptions::rebuild starts the map over)"),
            std::string::npos);
  const Localizer localizer(map);
  EXPECT_NE(test::error_of([&] { localizer.localize(dir_ / "nothing.jpg"); }).find("nothing.jpg"), std::string::npos);
  EXPECT_EQ(test::error_of([] { parse_match_mode("best"); }),
            "'best' is not a match mode (semantic, local, joint, clip-global, netvlad or patchnetvlad)");
}

// Warnings go to the caller's log callback; the library writes nothing to stderr itself.
TEST_F(Api, TheLibraryPrintsNothing) {
  testing::internal::CaptureStderr();
  const Map map = Map::open(map_file());
  Localizer(map, {.mode = MatchMode::Joint}).localize(query());
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(ApiSynthetic, TheSyntheticWorldIsAModelLikeAnyOther) {
  test::TempDir dir;
  const SyntheticSequences world = write_synthetic_world(dir.path());
  build_map(world.reference, dir / "map.fmloc", {.model = kSyntheticModel, .labels = world.labels});
  const Map map = Map::open(dir / "map.fmloc");
  const Sequence queries = read_queries(map, world.query);  // poses.csv without image files
  const Localizer localizer(map, {.mode = MatchMode::Local});  // S_pat from the simulated local features
  const Localization first = localizer.localize(image_inputs(queries.frames).front());
  ASSERT_TRUE(first.known());
  EXPECT_GT(first.matches[0].score, 0);
}

}  // namespace
}  // namespace fmloc
