#include "report/thumbnail.hpp"

// clang-format off
#include <cstdio>  // jpeglib.h needs FILE and size_t first
#include <jpeglib.h>
// clang-format on
#include <openssl/evp.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdlib>

#include "fmloc/core.hpp"
#include "image/decode.hpp"
#include "image/preprocess.hpp"

namespace fmloc {
namespace {

// A panorama is scaled down further so that its thumbnail is at most this many heights wide.
constexpr int kMaxAspect = 4;

// libjpeg reports a fatal error through error_exit, which must not return: it jumps back to the
// setjmp in encode_jpeg_guarded, which holds no C++ objects, so the jump skips no destructor.
struct JpegErrorManager {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void jpeg_fail(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

// Encodes rows of packed RGB into *buffer (malloc'ed by libjpeg; the caller frees it, also after a
// failure).
bool encode_jpeg_guarded(jpeg_compress_struct& cinfo, JpegErrorManager& err, const cv::Mat& rgb,
                         unsigned char** buffer, unsigned long* size) {
  if (setjmp(err.jump)) return false;
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, buffer, size);
  cinfo.image_width = static_cast<JDIMENSION>(rgb.cols);
  cinfo.image_height = static_cast<JDIMENSION>(rgb.rows);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, kThumbnailJpegQuality, TRUE);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(rgb.ptr<unsigned char>(static_cast<int>(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  return true;
}

std::string encode_jpeg(const cv::Mat& rgb) {
  jpeg_compress_struct cinfo{};  // zeroed, so that destroying it before creation is a no-op
  JpegErrorManager err{};
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = jpeg_fail;
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  const bool ok = encode_jpeg_guarded(cinfo, err, rgb, &buffer, &size);
  jpeg_destroy_compress(&cinfo);
  std::string jpeg = ok ? std::string(reinterpret_cast<const char*>(buffer), size) : std::string();
  std::free(buffer);
  if (!ok) throw Error(std::string("cannot encode a thumbnail as JPEG: ") + err.message);
  return jpeg;
}

}  // namespace

Thumbnail make_thumbnail(const Image& image, int height) {
  const Image converted = image.mode == ColorMode::RGB ? Image{} : to_rgb(image);
  const Image& rgb = image.mode == ColorMode::RGB ? image : converted;
  const double scale = std::min(double(height) / rgb.height, double(kMaxAspect) * height / rgb.width);
  const int width = std::max(1, static_cast<int>(std::lround(rgb.width * scale)));
  height = std::max(1, static_cast<int>(std::lround(rgb.height * scale)));
  const cv::Mat in(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.pixels.data()));
  cv::Mat out;
  cv::resize(in, out, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return {width, height, encode_jpeg(out)};
}

Thumbnail thumbnail_of_file(const std::filesystem::path& file, int height) {
  return make_thumbnail(decode_image_file(file), height);
}

std::string data_uri(std::string_view mime_type, std::string_view bytes) {
  std::string uri = "data:" + std::string(mime_type) + ";base64,";
  const std::size_t start = uri.size();
  uri.resize(start + 4 * ((bytes.size() + 2) / 3) + 1);  // EVP_EncodeBlock ends with a NUL
  // EVP_EncodeBlock counts in int: encode in chunks of whole 3-byte groups.
  constexpr std::size_t kChunk = 3 << 20;
  std::size_t written = start;
  for (std::size_t offset = 0; offset < bytes.size(); offset += kChunk) {
    const std::size_t n = std::min(kChunk, bytes.size() - offset);
    written += EVP_EncodeBlock(reinterpret_cast<unsigned char*>(uri.data() + written),
                               reinterpret_cast<const unsigned char*>(bytes.data() + offset), static_cast<int>(n));
  }
  uri.resize(written);
  return uri;
}

}  // namespace fmloc
