// Tests of fmloc report: thumbnails and data: URIs, and the page end to end with the real executable
// on the tiny CLIP model with real photographs (opened in headless Chromium) and on the synthetic
// world, whose frames have no images.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <unordered_set>

#include "image/decode.hpp"
#include "fmloc/core.hpp"
#include "localize/results_file.hpp"
#include "map/map_store.hpp"
#include "report/html_report.hpp"
#include "report/thumbnail.hpp"
#include "sim/simulated_scene_encoder.hpp"
#include "test_support.hpp"

extern char** environ;

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::run_cli;

constexpr const char* kChromium = "/usr/bin/chromium";

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

int count_lines(const std::string& text) { return static_cast<int>(std::ranges::count(text, '\n')); }

// Every match of the regex's first group, in order.
std::vector<std::string> captures(const std::string& text, const std::string& pattern) {
  std::vector<std::string> out;
  const std::regex re(pattern);
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    out.push_back((*it)[1]);
  return out;
}

// What the image's average colour is, per channel of its RGB form.
std::array<double, 3> mean_rgb(const Image& image) {
  std::array<double, 3> sum{};
  const int c = image.channels();
  for (std::size_t p = 0; p < image.pixels.size(); p += c)
    for (int k = 0; k < 3; ++k) sum[k] += image.pixels[p + (c >= 3 ? k : 0)];
  for (double& s : sum) s /= double(image.width) * image.height;
  return sum;
}

TEST(ReportThumbnail, DataUriIsBase64OfTheBytes) {
  EXPECT_EQ(data_uri("text/plain", ""), "data:text/plain;base64,");
  EXPECT_EQ(data_uri("text/plain", "f"), "data:text/plain;base64,Zg==");
  EXPECT_EQ(data_uri("text/plain", "fo"), "data:text/plain;base64,Zm8=");
  EXPECT_EQ(data_uri("text/plain", "foo"), "data:text/plain;base64,Zm9v");
  EXPECT_EQ(data_uri("text/plain", "foobar"), "data:text/plain;base64,Zm9vYmFy");
  EXPECT_EQ(data_uri("image/jpeg", std::string("\xff\xfe\x00", 3)), "data:image/jpeg;base64,//4A");
}

TEST(ReportThumbnail, ScalesRealPhotosToTheHeightKeepingTheirLook) {
  for (const char* name : {"pillow_hopper.jpg", "pillow_hopper_gray.jpg", "pillow_transparent_rgba.png"}) {
    const fs::path file = test::clip_testdata() / "images" / name;
    const Image original = decode_image_file(file);
    const Thumbnail thumbnail = thumbnail_of_file(file);
    EXPECT_EQ(thumbnail.height, kThumbnailHeight) << name;
    EXPECT_EQ(thumbnail.width, std::lround(original.width * double(kThumbnailHeight) / original.height)) << name;
    const Image decoded = decode_image(
        std::span(reinterpret_cast<const std::uint8_t*>(thumbnail.jpeg.data()), thumbnail.jpeg.size()), name);
    EXPECT_EQ(decoded.mode, ColorMode::RGB) << name;
    EXPECT_EQ(decoded.width, thumbnail.width) << name;
    EXPECT_EQ(decoded.height, thumbnail.height) << name;
    // Area averaging and JPEG keep the average colour within a few levels.
    const auto before = mean_rgb(original), after = mean_rgb(decoded);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(after[k], before[k], 3.0) << name << " channel " << k;
  }
}

TEST(ReportThumbnail, APanoramaIsCappedAtFourHeightsWide) {
  Image strip{1000, 10, ColorMode::L, std::vector<std::uint8_t>(1000 * 10, 200), {}};
  const Thumbnail thumbnail = make_thumbnail(strip);
  EXPECT_EQ(thumbnail.width, 4 * kThumbnailHeight);
  EXPECT_EQ(thumbnail.height, 6);
}

TEST(ReportThumbnail, ACorruptImageFailsNamingTheFile) {
  const test::TempDir dir;
  test::write_bytes(dir / "broken.jpg", "\xff\xd8\xff not really");
  EXPECT_NE(test::error_of([&] { thumbnail_of_file(dir / "broken.jpg"); }).find("broken.jpg"), std::string::npos);
}

TEST(ReportHtml, EscapesEveryMarkupCharacter) {
  EXPECT_EQ(html_escape("<a href=\"x\">Tom & Jerry's</a>"),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/a&gt;");
  EXPECT_EQ(html_escape("plain text"), "plain text");
}

// ---- end to end --------------------------------------------------------------------------------

// The page needs nothing from anywhere: no URL outside its data: URIs (base64 has no ':').
void expect_self_contained(const std::string& html) {
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("src=\"/"), std::string::npos);
  EXPECT_EQ(count_of(html, "src=\""), count_of(html, "src=\"data:image/jpeg;base64,"));
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
}

std::vector<std::string> report_args(const fs::path& map, const fs::path& results, const fs::path& queries,
                                     const fs::path& out, const fs::path& references = {}) {
  std::vector<std::string> args = {"report", "--map", map.string(), "--results", results.string(),
                                   "--sequence", queries.string(), "--out", out.string()};
  if (!references.empty()) args.insert(args.end(), {"--reference", references.string()});
  return args;
}

// Runs argv[0] (no shell) under a time limit, stdout to out_file and stderr discarded; its exit status.
int run_program(const std::vector<std::string>& argv, const fs::path& out_file) {
  std::vector<std::string> command = {"/usr/bin/timeout", "60"};
  command.insert(command.end(), argv.begin(), argv.end());
  std::vector<char*> c_argv;
  for (std::string& a : command) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, c_argv[0], &actions, nullptr, c_argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return -1;
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Headless Chromium on a page from disk, with a fresh profile; `mode` is --dump-dom (the DOM after
// the page loaded, on stdout) or --screenshot=FILE.
int run_chromium(const fs::path& page, const std::string& mode, const fs::path& scratch, const fs::path& out_file) {
  static int profiles = 0;
  const fs::path profile = scratch / ("chromium-profile-" + std::to_string(profiles++));
  return run_program({kChromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                      "--disable-background-networking", "--disable-component-update", "--disable-sync",
                      "--user-data-dir=" + profile.string(), "--window-size=1200,2000", "--virtual-time-budget=5000",
                      mode, "file://" + fs::absolute(page).string()},
                     out_file);
}

TEST(ReportCli, PageOfRealPhotosRendersInChromium) {
  const test::TempDir dir;
  test::write_photo_sequences(dir.path(), 1, "\"lab & <b>x</b>\"");
  const fs::path map = dir / "map.sqlite", results = dir / "results.csv", page_dir = dir / "page";
  const auto built = run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(), "--sequence",
                              (dir / "ref").string(), "--out", map.string()});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const auto localized = run_cli({"localize", "--map", map.string(), "--sequence", (dir / "query").string(), "--out",
                                  results.string()});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
  const auto reported = run_cli(report_args(map, results, dir / "query", page_dir, dir / "ref"));
  ASSERT_EQ(reported.exit_code, 0) << reported.err;
  // Each image once: the three queries and the references they matched.
  std::set<std::string> matched;
  for (const ResultRow& row : read_results_csv(results))
    if (row.rank == 1) matched.insert(*row.reference);
  // The page embeds images of the folders passed only: without --reference, not even the map's own
  // reference images (a map from someone else could name any file).
  const auto queries_only = run_cli(report_args(map, results, dir / "query", dir / "queries_only"));
  ASSERT_EQ(queries_only.exit_code, 0) << queries_only.err;
  EXPECT_NE(queries_only.err.find("3 thumbnails, images not found: " + std::to_string(matched.size())),
            std::string::npos)
      << queries_only.err;
  EXPECT_NE(reported.err.find("3 queries (0 refused), 3 in the gallery, " + std::to_string(3 + matched.size()) +
                              " thumbnails, images not found: 0"),
            std::string::npos)
      << reported.err;
  const std::string html = read_file(page_dir / "index.html");
  expect_self_contained(html);

  // The table, the plot and the gallery.
  EXPECT_NE(html.find("<tr class=\"total\"><td>total</td><td>3</td><td>3</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>lab &amp; &lt;b&gt;x&lt;/b&gt;</td>"), std::string::npos);
  EXPECT_EQ(html.find("<b>x</b>"), std::string::npos);
  EXPECT_EQ(count_of(html, "<circle class=\"ref\""), 5);
  EXPECT_EQ(count_of(html, "<circle class=\"query\""), 3);
  EXPECT_EQ(count_of(html, "<line class=\"match\""), 3);
  EXPECT_EQ(count_of(html, "<div class=\"entry\""), 3);
  EXPECT_EQ(count_of(html, "<img "), 6);
  EXPECT_EQ(count_of(html, "class=\"no-image\""), 0);
  // The errors are the distances to the rank-1 references (all poses lie on the x axis), worst first.
  const std::map<std::string, double> query_x = {
      {"pillow_hopper_gray.jpg", 1.2}, {"derived_crop_235x224.png", 0.5}, {"vpr_q3_portrait.jpg", 3.1}};
  std::vector<double> expected;
  for (const ResultRow& row : read_results_csv(results))
    if (row.rank == 1) expected.push_back(std::abs(query_x.at(row.query) - row.pose->t[0]));
  std::ranges::sort(expected, std::greater<>());
  std::vector<std::string> expected_text;
  for (double e : expected) {
    char text[32];
    std::snprintf(text, sizeof text, "%.2f m", e);
    expected_text.push_back(text);
  }
  EXPECT_EQ(captures(html, "<span class=\"error\"[^>]*>([^<]*)</span>"), expected_text);

  // A refused query comes first, with no line and no reference image.
  std::string edited;
  for (const std::string& line : captures(read_file(results), "([^\n]*)\n"))
    if (!line.starts_with("vpr_q3_portrait.jpg,")) edited += line + "\n";
  test::write_bytes(dir / "refused.csv", edited + "vpr_q3_portrait.jpg,1,unknown,,,,,,,,,,,,\n");
  const auto refused = run_cli(report_args(map, dir / "refused.csv", dir / "query", dir / "refused", dir / "ref"));
  ASSERT_EQ(refused.exit_code, 0) << refused.err;
  const std::string refused_html = read_file(dir / "refused" / "index.html");
  EXPECT_EQ(count_of(refused_html, "<circle class=\"query refused\""), 1);
  EXPECT_EQ(count_of(refused_html, "<line class=\"match\""), 2);
  EXPECT_EQ(count_of(refused_html, "<img "), 5);
  const auto badges = captures(refused_html, "<span class=\"error\"[^>]*>([^<]*)</span>");
  ASSERT_EQ(badges.size(), 3u);
  EXPECT_EQ(badges[0], "refused");
  EXPECT_NE(refused_html.find("<tr class=\"total\"><td>total</td><td>3</td><td>2</td>"), std::string::npos);

  // A map of images without poses cannot be drawn.
  fs::create_directories(dir / "unposed");
  for (const auto& entry : fs::directory_iterator(dir / "ref"))
    if (entry.path().extension() != ".csv") test::copy_file(entry.path(), dir / "unposed" / entry.path().filename());
  ASSERT_EQ(run_cli({"map", "build", "--model", (test::clip_testdata() / "tiny-a").string(), "--sequence",
                     (dir / "unposed").string(), "--out", (dir / "unposed.sqlite").string()})
                .exit_code,
            0);
  const auto unposed = run_cli(report_args(dir / "unposed.sqlite", results, dir / "query", dir / "unposed_page"));
  EXPECT_EQ(unposed.exit_code, 1);
  EXPECT_NE(unposed.err.find("unposed.sqlite: frame \"pillow_dogs_progressive.jpg\" has no pose"), std::string::npos)
      << unposed.err;

  if (!fs::exists(kChromium))
    GTEST_SKIP() << kChromium << " is missing (Debian's chromium package; scripts/install-deps.sh and so CI install it)";
  // The DOM after loading, with each image's natural width written into it by a script that only
  // this test's copy of the page has.
  std::string probe = html;
  probe.insert(probe.rfind("</body>"),
               "<script>addEventListener('load', () => { const p = document.createElement('pre'); "
               "p.id = 'natural-widths'; p.textContent = [...document.images].map(i => i.naturalWidth).join(','); "
               "document.body.append(p); });</script>\n");
  test::write_bytes(dir / "probe.html", probe);
  ASSERT_EQ(run_chromium(dir / "probe.html", "--dump-dom", dir.path(), dir / "dom.html"), 0);
  const std::string dom = read_file(dir / "dom.html");
  EXPECT_EQ(count_of(dom, "<svg class=\"trajectories\""), 1) << dom.substr(0, 2000);
  EXPECT_EQ(count_of(dom, "<circle class=\"ref\""), 5);
  EXPECT_EQ(count_of(dom, "<circle class=\"query\""), 3);
  EXPECT_EQ(count_of(dom, "<line class=\"match\""), 3);
  EXPECT_EQ(count_of(dom, "<img "), 6);
  const auto widths = captures(dom, "<pre id=\"natural-widths\">([^<]*)</pre>");
  ASSERT_EQ(widths.size(), 1u) << dom.substr(dom.size() > 2000 ? dom.size() - 2000 : 0);
  const auto each = captures(widths[0] + ",", "([^,]*),");
  ASSERT_EQ(each.size(), 6u) << widths[0];
  for (const std::string& w : each) EXPECT_GT(std::stoi(w), 0) << widths[0];

  // The screenshot of the page itself: photographs (many colours), and the plot's red reference and
  // blue query circles, more of each than the legend's one.
  ASSERT_EQ(run_chromium(page_dir / "index.html", "--screenshot=" + (dir / "shot.png").string(), dir.path(),
                         dir / "shot.txt"),
            0);
  const Image shot = decode_image_file(dir / "shot.png");
  ASSERT_GE(shot.channels(), 3);
  EXPECT_EQ(shot.width, 1200);
  std::unordered_set<std::uint32_t> colours;
  int red = 0, blue = 0;
  const auto near = [](const std::uint8_t* p, int r, int g, int b) {
    return std::abs(p[0] - r) <= 3 && std::abs(p[1] - g) <= 3 && std::abs(p[2] - b) <= 3;
  };
  for (std::size_t p = 0; p < shot.pixels.size(); p += shot.channels()) {
    const std::uint8_t* px = &shot.pixels[p];
    colours.insert(px[0] << 16 | px[1] << 8 | px[2]);
    red += near(px, 0xd6, 0x20, 0x20);
    blue += near(px, 0x1f, 0x5f, 0xd0);
  }
  EXPECT_GT(colours.size(), 1000u);
  EXPECT_GT(red, 5 * 20) << "reference circles";
  EXPECT_GT(blue, 3 * 35) << "query circles";
}

void write_synthetic_world(const fs::path& dir) {
  const SyntheticWorld world = SyntheticWorld::office_floor();
  write_synthetic_sequences(world, dir);
  std::string labels;
  for (const std::string& label : world.labels()) labels += label + '\n';
  test::write_bytes(dir / "labels.txt", labels);
  const auto built = run_cli({"map", "build", "--model", std::string(kSyntheticModel), "--sequence",
                              (dir / "reference").string(), "--labels", (dir / "labels.txt").string(), "--out",
                              (dir / "map.sqlite").string()});
  ASSERT_EQ(built.exit_code, 0) << built.err;
  const auto localized = run_cli({"localize", "--map", (dir / "map.sqlite").string(), "--sequence",
                                  (dir / "query").string(), "--out", (dir / "results.csv").string()});
  ASSERT_EQ(localized.exit_code, 0) << localized.err;
}

TEST(ReportCli, SyntheticWorldShowsPlaceholdersAndAnyPlane) {
  const test::TempDir dir;
  write_synthetic_world(dir.path());
  const auto args = report_args(dir / "map.sqlite", dir / "results.csv", dir / "query", dir / "page");
  const auto reported = run_cli(args);
  ASSERT_EQ(reported.exit_code, 0) << reported.err;
  EXPECT_NE(reported.err.find("100 queries (0 refused), 100 in the gallery, 0 thumbnails"), std::string::npos)
      << reported.err;
  const std::string html = read_file(dir / "page" / "index.html");
  expect_self_contained(html);
  EXPECT_NE(html.find("SYNTHETIC"), std::string::npos);
  EXPECT_NE(html.find("images shown are not on this disk, so their boxes show the name instead"), std::string::npos);
  EXPECT_EQ(count_of(html, "<circle class=\"ref\""), 200);
  EXPECT_EQ(count_of(html, "<circle class=\"query\""), 100);
  EXPECT_EQ(count_of(html, "<line class=\"match\""), 100);
  EXPECT_EQ(count_of(html, "<div class=\"entry\""), 100);
  EXPECT_EQ(count_of(html, "<img "), 0);
  EXPECT_EQ(count_of(html, "class=\"no-image\""), 200);
  EXPECT_NE(html.find(">query_0000.png<br>(no image file)</div>"), std::string::npos);
  // The floor plan (20 x 16 m) in x-y: the plot is about as high as wide.
  const auto heights = captures(html, "<svg class=\"trajectories\" width=\"[0-9]+\" height=\"([0-9]+)\"");
  ASSERT_EQ(heights.size(), 1u);
  EXPECT_GT(std::stoi(heights[0]), 600);

  // In y-z every camera is at the same height: one row of circles, the plot at its least height.
  auto yz = args;
  yz.insert(yz.end(), {"--plane", "yz", "--gallery", "10", "--out", (dir / "yz").string()});
  const auto side = run_cli(yz);
  ASSERT_EQ(side.exit_code, 0) << side.err;
  const std::string yz_html = read_file(dir / "yz" / "index.html");
  EXPECT_NE(yz_html.find("Trajectories (y-z plane)"), std::string::npos);
  EXPECT_EQ(count_of(yz_html, "<div class=\"entry\""), 10);
  EXPECT_EQ(count_of(yz_html, "<circle class=\"ref\""), 200);
  const auto cys = captures(yz_html, "<circle class=\"(?:ref|query)\" cx=\"[-0-9.]+\" cy=\"([-0-9.]+)\"");
  ASSERT_EQ(cys.size(), 300u);
  EXPECT_EQ(std::set<std::string>(cys.begin(), cys.end()).size(), 1u);
  const auto yz_heights = captures(yz_html, "<svg class=\"trajectories\" width=\"[0-9]+\" height=\"([0-9]+)\"");
  ASSERT_EQ(yz_heights.size(), 1u);
  EXPECT_LT(std::stoi(yz_heights[0]), 300);
}

// The page embeds only images inside the folders passed to it. An empty --reference (or a folder
// that is not there) is no folder: it lets in nothing, where its canonical form "" let in every
// path on disk.
TEST(ReportCli, EmptyOrMissingReferenceFolderEmbedsNothing) {
  const test::TempDir dir;
  write_synthetic_world(dir.path());
  // Real images where the map says its reference images are.
  const fs::path photo = test::clip_testdata() / "images" / "derived_crop_235x224.png";
  const std::vector<StoredFrame> frames = MapStore::open(dir / "map.sqlite", MapStore::Mode::ReadOnly).frames();
  for (const StoredFrame& f : frames) {
    fs::create_directories(fs::path(f.frame.path).parent_path());
    fs::copy_file(photo, f.frame.path, fs::copy_options::overwrite_existing);
  }
  const auto thumbnails_with = [&](const std::vector<std::string>& extra) {
    auto args = report_args(dir / "map.sqlite", dir / "results.csv", dir / "query", dir / "page");
    args.insert(args.end(), {"--gallery", "3"});
    args.insert(args.end(), extra.begin(), extra.end());
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.err;
  };
  EXPECT_NE(thumbnails_with({}).find(", 0 thumbnails"), std::string::npos);
  EXPECT_NE(thumbnails_with({"--reference", ""}).find(", 0 thumbnails"), std::string::npos);
  EXPECT_NE(thumbnails_with({"--reference", (dir / "no-such-folder" / "..").string()}).find(", 0 thumbnails"),
            std::string::npos);
  EXPECT_EQ(thumbnails_with({"--reference", fs::path(frames.front().frame.path).parent_path().string()})
                .find(", 0 thumbnails"),
            std::string::npos);
}

TEST(ReportCli, BadInputFailsWithOneLineNamingTheProblem) {
  const test::TempDir dir;
  write_synthetic_world(dir.path());
  const fs::path map = dir / "map.sqlite", results = dir / "results.csv", queries = dir / "query";
  const auto expect_failure = [&](std::vector<std::string> args, const std::string& message) {
    const auto r = run_cli(args);
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir / "page" / "index.html"));
  };
  expect_failure(report_args(map, dir / "missing.csv", queries, dir / "page"), "missing.csv");
  expect_failure(report_args(dir / "missing.sqlite", results, queries, dir / "page"), "missing.sqlite");
  test::write_bytes(dir / "stranger.csv",
                    "query,rank,reference,score,s_obj,s_room,room,objects,tx,ty,tz,qx,qy,qz,qw\n"
                    "query_0000.png,1,no_such_frame.png,1,1,1,,,0,0,0,0,0,0,1\n");
  expect_failure(report_args(map, dir / "stranger.csv", queries, dir / "page"),
                 "stranger.csv: reference \"no_such_frame.png\" is not a frame of the map");
  auto plane = report_args(map, results, queries, dir / "page");
  plane.insert(plane.end(), {"--plane", "top"});
  expect_failure(plane, "--plane: 'top' is not a plane (xy, xz or yz)");
}

}  // namespace
}  // namespace fmloc
