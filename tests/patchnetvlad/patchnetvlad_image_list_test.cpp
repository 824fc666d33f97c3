#include <gtest/gtest.h>

#include <filesystem>

#include "fmloc/core.hpp"
#include "fmloc/patchnetvlad.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

namespace fs = std::filesystem;
using test::error_of;
using test::TempDir;

using Paths = std::vector<fs::path>;

// The test data's list, as feature_extract.py reads it: paths as written, relative to the folder it
// is run from.
TEST(PatchNetVladImageList, ReadsTheTestDataList) {
  const fs::path folder = test::testdata("patchnetvlad");
  const Paths images = patchnetvlad_image_list(folder / "index_images.txt");
  EXPECT_EQ(images, (Paths{"images/tokyo_db.png", "images/vpr_q1.jpg", "images/flower.jpg",
                           "images/dogs_progressive.jpg"}));
  for (const fs::path& image : images) EXPECT_TRUE(fs::is_regular_file(folder / image)) << image;
}

// A folder as gen_image_file_list.py lists it: natural order of the top-level files with its extensions.
TEST(PatchNetVladImageList, ListsAFolderAsGenImageFileListDoes) {
  const TempDir dir;
  for (const char* name : {"img10.jpg", "img2.JPG", "img1.png", "img02.jpeg", "c.tif", "p.ppm", "q.bmp", "r.pgm",
                           ".hidden.jpg", "noext", "notes.txt", "b.tiff", "e.webp"})
    test::write_bytes(dir / name, "x");
  fs::create_directories(dir / "folder.jpg");
  fs::create_directories(dir / "sub");
  test::write_bytes(dir / "sub/deeper.jpg", "x");
  EXPECT_EQ(patchnetvlad_image_list(dir.path()),
            (Paths{dir / "c.tif", dir / "img1.png", dir / "img2.JPG", dir / "img02.jpeg", dir / "img10.jpg",
                   dir / "p.ppm", dir / "q.bmp", dir / "r.pgm"}));
}

TEST(PatchNetVladImageList, ReadsListLinesAsTheyStand) {
  const TempDir dir;
  test::write_bytes(dir / "list.txt", "a/x.jpg\r\n b.png\rc d.jpg\n");
  EXPECT_EQ(patchnetvlad_image_list(dir / "list.txt"), (Paths{"a/x.jpg", " b.png", "c d.jpg"}));
  test::write_bytes(dir / "no_newline.txt", "only.jpg");
  EXPECT_EQ(patchnetvlad_image_list(dir / "no_newline.txt"), (Paths{"only.jpg"}));
}

TEST(PatchNetVladImageList, RefusesSameStemsEmptyLinesAndNothing) {
  const TempDir dir;
  test::write_bytes(dir / "list.txt", "a/x.jpg\nb/y.jpg\nc/x.png\n");
  EXPECT_EQ(error_of([&] { patchnetvlad_image_list(dir / "list.txt"); }),
            (dir / "list.txt").string() +
                ": a/x.jpg and c/x.png have the same name 'x', and their patch feature files would too");
  test::write_bytes(dir / "blank.txt", "a.jpg\n\nb.jpg\n");
  EXPECT_EQ(error_of([&] { patchnetvlad_image_list(dir / "blank.txt"); }),
            (dir / "blank.txt").string() + ": line 2 is empty, not the path of an image");
  test::write_bytes(dir / "empty.txt", "");
  EXPECT_EQ(error_of([&] { patchnetvlad_image_list(dir / "empty.txt"); }), (dir / "empty.txt").string() + ": lists no image");
  EXPECT_NE(error_of([&] { patchnetvlad_image_list(dir / "missing.txt"); }).find("cannot open"), std::string::npos);

  fs::create_directories(dir / "images");
  EXPECT_EQ(error_of([&] { patchnetvlad_image_list(dir / "images"); }),
            (dir / "images").string() + ": no image files (.jpg, .jpeg, .png, .ppm, .bmp, .pgm, .tif) in the folder");
  test::write_bytes(dir / "images/x.jpg", "x");
  test::write_bytes(dir / "images/x.png", "x");
  const std::string message = error_of([&] { patchnetvlad_image_list(dir / "images"); });
  EXPECT_NE(message.find("x.jpg and "), std::string::npos) << message;
  EXPECT_NE(message.find("x.png have the same name 'x'"), std::string::npos) << message;
}

}  // namespace
}  // namespace fmloc
