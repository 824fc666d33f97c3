#include "image/resize.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "fmloc/core.hpp"
#include "io/cpu_features.hpp"

// Pillow's x86-64 build rounds every product before adding it; a fused multiply-add (GCC's default
// for C++ where the CPU has FMA) would change the last bit of a filter weight, and with it, rarely,
// a fixed-point weight.
#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

namespace fmloc {
namespace {

constexpr int kPrecisionBits = 22;  // Pillow's PRECISION_BITS: 32 - 8 bits of pixel - 2 of headroom
constexpr int kVectorTaps = 8;      // windows are padded to whole vectors: no scalar remainder

void check_image(const Image& in) {
  if (!in.consistent()) throw std::invalid_argument("resize: inconsistent image buffers");
}

Image blank_like(const Image& in, int width, int height) {
  Image out;
  out.width = width;
  out.height = height;
  out.mode = in.mode;
  out.palette = in.palette;
  out.pixels.assign(std::size_t(width) * height * in.channels(), 0);
  return out;
}

// Pillow's bicubic kernel (a = -0.5), with its operation order.
double bicubic_kernel(double x) {
  constexpr double a = -0.5;
  if (x < 0.0) x = -x;
  if (x < 1.0) return ((a + 2.0) * x - (a + 3.0)) * x * x + 1;
  if (x < 2.0) return (((x - 5) * x + 8) * x - 4) * a;
  return 0.0;
}

// Pillow's bilinear (triangle) kernel.
double bilinear_kernel(double x) {
  if (x < 0.0) x = -x;
  if (x < 1.0) return 1.0 - x;
  return 0.0;
}

// Pillow's filters: the kernel and its support at scale 1.
struct Filter {
  double (*kernel)(double);
  double support;
};

Filter filter_of(ResampleFilter filter) {
  return filter == ResampleFilter::Bilinear ? Filter{bilinear_kernel, 1.0} : Filter{bicubic_kernel, 2.0};
}

// One pass along an axis, for output indices [first, first + count): output k reads source
// samples [start[k], start[k] + taps) with weights[k * taps + j], in 2^22 fixed point. The weights
// are Pillow's (precompute_coeffs + normalize_coeffs_8bpc); the window is padded with zero weights
// to a whole number of vectors where the source is long enough.
struct Pass {
  int taps = 0;
  std::vector<int> start;
  std::vector<std::int32_t> weights;
};

Pass filter_pass(const Filter& filter, int in_size, int out_size, int first, int count) {
  const double scale = static_cast<double>(in_size) / out_size;
  const double filterscale = std::max(scale, 1.0);  // antialias: widen the kernel when shrinking
  const double support = filter.support * filterscale;
  const double inv_filterscale = 1.0 / filterscale;

  std::vector<int> lo(count), hi(count);
  int widest = 0;
  for (int k = 0; k < count; ++k) {
    const double center = (first + k + 0.5) * scale;
    lo[k] = std::max(0, static_cast<int>(center - support + 0.5));
    hi[k] = std::min(in_size, static_cast<int>(center + support + 0.5));
    widest = std::max(widest, hi[k] - lo[k]);
  }

  Pass pass;
  pass.taps = std::min((widest + kVectorTaps - 1) / kVectorTaps * kVectorTaps, in_size);
  pass.start.resize(count);
  pass.weights.assign(std::size_t(count) * pass.taps, 0);
  std::vector<double> w(widest);
  for (int k = 0; k < count; ++k) {
    const double center = (first + k + 0.5) * scale;
    const int n = hi[k] - lo[k];
    double sum = 0.0;
    for (int j = 0; j < n; ++j) {
      w[j] = filter.kernel((j + lo[k] - center + 0.5) * inv_filterscale);
      sum += w[j];
    }
    pass.start[k] = std::min(lo[k], in_size - pass.taps);
    std::int32_t* out = &pass.weights[std::size_t(k) * pass.taps + (lo[k] - pass.start[k])];
    for (int j = 0; j < n; ++j) {
      const double v = sum != 0.0 ? w[j] / sum : w[j];
      out[j] = static_cast<std::int32_t>(v < 0 ? -0.5 + v * (1 << kPrecisionBits)
                                               : 0.5 + v * (1 << kPrecisionBits));
    }
  }
  return pass;
}

std::uint8_t clip8(std::int32_t sum) {
  return static_cast<std::uint8_t>(std::clamp(sum >> kPrecisionBits, 0, 255));
}

constexpr std::int32_t kHalf = 1 << (kPrecisionBits - 1);  // rounds the fixed-point sum

// The horizontal pass over one row of C-channel pixels. The row is first split into one int32 plane
// per channel, so that every output sample is a dot product of its weights with a contiguous run of
// samples: a loop that vectorises, with the C channels as independent sums. Integer sums, so the
// AVX2 and AVX-512 copies (SSE2 has no 32-bit multiply) give the same bytes as the baseline one.
template <int C>
[[gnu::always_inline]] inline void resample_row(const std::uint8_t* row, int in_width, const Pass& pass,
                                               std::int32_t* planes, std::uint8_t* out) {
  for (int c = 0; c < C; ++c)
    for (int i = 0; i < in_width; ++i) planes[std::size_t(c) * in_width + i] = row[i * C + c];
  const int taps = pass.taps;
  for (std::size_t x = 0; x < pass.start.size(); ++x) {
    const std::int32_t* w = &pass.weights[x * taps];
    const std::int32_t* src = planes + pass.start[x];
    std::int32_t sum[C];
    std::fill_n(sum, C, kHalf);
    for (int j = 0; j < taps; ++j)
      for (int c = 0; c < C; ++c) sum[c] += w[j] * src[std::size_t(c) * in_width + j];
    for (int c = 0; c < C; ++c) out[x * C + c] = clip8(sum[c]);
  }
}

// The vertical pass's step: sum[e] += weight · src[e].
[[gnu::always_inline]] inline void accumulate_row(const std::uint8_t* src, std::int32_t weight, std::int32_t* sum,
                                                 std::size_t n) {
  for (std::size_t e = 0; e < n; ++e) sum[e] += weight * src[e];
}

using RowResampler = void (*)(const std::uint8_t*, int, const Pass&, std::int32_t*, std::uint8_t*);
using RowAccumulator = void (*)(const std::uint8_t*, std::int32_t, std::int32_t*, std::size_t);

// Both passes compiled for the baseline, AVX2 and AVX-512, and chosen by the CPU (io/cpu_features.hpp).
template <int C>
void resample_row_baseline(const std::uint8_t* row, int in_width, const Pass& pass, std::int32_t* planes,
                           std::uint8_t* out) {
  resample_row<C>(row, in_width, pass, planes, out);
}
void accumulate_row_baseline(const std::uint8_t* src, std::int32_t weight, std::int32_t* sum, std::size_t n) {
  accumulate_row(src, weight, sum, n);
}
#if defined(__x86_64__)
template <int C>
__attribute__((target("avx2"))) void resample_row_avx2(const std::uint8_t* row, int in_width, const Pass& pass,
                                                       std::int32_t* planes, std::uint8_t* out) {
  resample_row<C>(row, in_width, pass, planes, out);
}
template <int C>
__attribute__((target("avx512f"))) void resample_row_avx512(const std::uint8_t* row, int in_width, const Pass& pass,
                                                           std::int32_t* planes, std::uint8_t* out) {
  resample_row<C>(row, in_width, pass, planes, out);
}
__attribute__((target("avx2"))) void accumulate_row_avx2(const std::uint8_t* src, std::int32_t weight,
                                                         std::int32_t* sum, std::size_t n) {
  accumulate_row(src, weight, sum, n);
}
__attribute__((target("avx512f"))) void accumulate_row_avx512(const std::uint8_t* src, std::int32_t weight,
                                                             std::int32_t* sum, std::size_t n) {
  accumulate_row(src, weight, sum, n);
}
#endif

template <int C>
RowResampler resampler_for_cpu() {
#if defined(__x86_64__)
  if (vector_isa() == VectorIsa::Avx512) return resample_row_avx512<C>;
  if (vector_isa() == VectorIsa::Avx2) return resample_row_avx2<C>;
#endif
  return resample_row_baseline<C>;
}

RowResampler row_resampler(int channels) {
  switch (channels) {
    case 1: return resampler_for_cpu<1>();
    case 2: return resampler_for_cpu<2>();
    case 3: return resampler_for_cpu<3>();
    case 4: return resampler_for_cpu<4>();
  }
  throw std::invalid_argument("resize: unsupported channel count " + std::to_string(channels));
}

RowAccumulator row_accumulator() {
#if defined(__x86_64__)
  if (vector_isa() == VectorIsa::Avx512) return accumulate_row_avx512;
  if (vector_isa() == VectorIsa::Avx2) return accumulate_row_avx2;
#endif
  return accumulate_row_baseline;
}

// Pillow's ImagingResampleInner: the horizontal pass first, each pass only if that size changes,
// each rounding to bytes. The horizontally resampled rows stream through a ring of `taps` rows: the
// vertical windows only move down, so each source row is resampled once, when a window first
// reaches it, and rows no window reads are skipped.
Image resize_filtered(const Image& in, int width, int height, const Region& r, const Filter& filter) {
  const int channels = in.channels();
  Image out = blank_like(in, r.width, r.height);
  const std::size_t in_stride = std::size_t(in.width) * channels;
  const std::size_t row_bytes = std::size_t(r.width) * channels;
  const bool horizontal = width != in.width, vertical = height != in.height;

  Pass columns;
  RowResampler resample_row = nullptr;
  std::vector<std::int32_t> planes;
  if (horizontal) {
    columns = filter_pass(filter, in.width, width, r.left, r.width);
    resample_row = row_resampler(channels);
    planes.resize(in_stride);
  }
  const auto source_row = [&](int y) { return in.pixels.data() + std::size_t(y) * in_stride; };
  if (!vertical) {
    for (int y = 0; y < r.height; ++y)
      resample_row(source_row(r.top + y), in.width, columns, planes.data(),
                   &out.pixels[y * row_bytes]);
    return out;
  }

  const Pass rows = filter_pass(filter, in.height, height, r.top, r.height);
  std::vector<std::uint8_t> ring(horizontal ? rows.taps * row_bytes : 0);
  // Row y of the vertical pass's input: from the ring, or the source itself when the width stays.
  const auto ring_row = [&](int y) { return &ring[std::size_t(y % rows.taps) * row_bytes]; };
  const auto input_row = [&](int y) -> const std::uint8_t* {
    return horizontal ? ring_row(y) : source_row(y) + r.left * channels;
  };
  std::vector<std::int32_t> sum(row_bytes);
  const RowAccumulator accumulate = row_accumulator();
  int next_row = 0;  // the first row not resampled into the ring yet
  for (int k = 0; k < r.height; ++k) {
    const int first = rows.start[k];
    if (horizontal) {
      for (int y = std::max(next_row, first); y < first + rows.taps; ++y)
        resample_row(source_row(y), in.width, columns, planes.data(), ring_row(y));
      next_row = first + rows.taps;
    }
    std::fill(sum.begin(), sum.end(), kHalf);
    for (int j = 0; j < rows.taps; ++j)
      accumulate(input_row(first + j), rows.weights[std::size_t(k) * rows.taps + j], sum.data(), row_bytes);
    std::uint8_t* dst = &out.pixels[k * row_bytes];
    for (std::size_t e = 0; e < row_bytes; ++e) dst[e] = clip8(sum[e]);
  }
  return out;
}

// Pillow's NEAREST (ImagingScaleAffine), which it uses for P whatever filter is asked for: the
// source index of output i is the running sum step/2 + step + step + ... (in double), truncated.
std::vector<int> nearest_sources(int in_size, int out_size, int first, int count) {
  const double step = static_cast<double>(in_size) / out_size;
  double position = step * 0.5;
  std::vector<int> sources(count);
  for (int i = 0; i < first + count; ++i, position += step)
    if (i >= first) sources[i - first] = static_cast<int>(position);
  return sources;
}

Image resize_nearest(const Image& in, int width, int height, const Region& r) {
  const int channels = in.channels();
  Image out = blank_like(in, r.width, r.height);
  const std::vector<int> xs = nearest_sources(in.width, width, r.left, r.width);
  const std::vector<int> ys = nearest_sources(in.height, height, r.top, r.height);
  for (int y = 0; y < r.height; ++y) {
    if (ys[y] >= in.height) continue;  // Pillow leaves pixels past the source at zero
    const std::uint8_t* row = &in.pixels[std::size_t(ys[y]) * in.width * channels];
    std::uint8_t* dst = &out.pixels[std::size_t(y) * r.width * channels];
    for (int x = 0; x < r.width; ++x)
      if (xs[x] < in.width)
        std::copy_n(row + std::size_t(xs[x]) * channels, channels, dst + x * channels);
  }
  return out;
}

// Pillow resizes RGBA and LA as "RGBa" and "La": colour premultiplied by alpha, with these integer
// roundings (MULDIV255 there, and CLIP8(255 * c / a) back).
std::uint8_t premultiply(unsigned c, unsigned a) {
  const unsigned t = c * a + 128;
  return static_cast<std::uint8_t>((t + (t >> 8)) >> 8);
}

std::uint8_t unpremultiply(unsigned c, unsigned a) {
  if (a == 0 || a == 255) return static_cast<std::uint8_t>(c);
  return static_cast<std::uint8_t>(std::min(255u, 255 * c / a));
}

bool has_alpha(ColorMode mode) { return mode == ColorMode::RGBA || mode == ColorMode::LA; }

// Applies f(colour, alpha) to every colour channel; alpha is the last channel.
template <class F>
void map_colour(Image& image, F f) {
  const int channels = image.channels();
  for (std::size_t p = 0; p < image.pixels.size(); p += channels)
    for (int c = 0; c < channels - 1; ++c)
      image.pixels[p + c] = f(image.pixels[p + c], image.pixels[p + channels - 1]);
}

}  // namespace

ImageSize shorter_side_size(int width, int height, int size) {
  if (width <= 0 || height <= 0 || size <= 0)
    throw std::invalid_argument("shorter_side_size: sizes must be positive");
  // Python's int(size * long / short): an exact product, one correctly rounded division,
  // truncation.
  const auto longer = [&](int shorter, int longer_side) {
    const double v = static_cast<double>(std::int64_t(size) * longer_side) / shorter;
    if (v > std::numeric_limits<int>::max())
      throw Error(fmt::format("a {}x{} image is too elongated to resize to {} on its shorter side",
                              width, height, size));
    return static_cast<int>(v);
  };
  if (width <= height) return {size, longer(width, height)};
  return {longer(height, width), size};
}

Image resize_region(const Image& in, int width, int height, const Region& region, ResampleFilter filter) {
  check_image(in);
  if (width <= 0 || height <= 0 || region.left < 0 || region.top < 0 || region.width <= 0 ||
      region.height <= 0 || region.left + region.width > width ||
      region.top + region.height > height)
    throw std::invalid_argument("resize: the region must lie inside the output size");
  if (width == in.width && height == in.height) return crop(in, region);
  if (in.mode == ColorMode::P) return resize_nearest(in, width, height, region);
  if (!has_alpha(in.mode)) return resize_filtered(in, width, height, region, filter_of(filter));
  Image premultiplied = in;
  map_colour(premultiplied, premultiply);
  Image out = resize_filtered(premultiplied, width, height, region, filter_of(filter));
  map_colour(out, unpremultiply);
  return out;
}

Image resize(const Image& in, int width, int height, ResampleFilter filter) {
  return resize_region(in, width, height, {0, 0, width, height}, filter);
}

Image resize_shorter_side(const Image& in, int size) {
  const ImageSize out = shorter_side_size(in.width, in.height, size);
  return resize(in, out.width, out.height);
}

Image crop(const Image& in, const Region& region) {
  check_image(in);
  if (region.width <= 0 || region.height <= 0)
    throw std::invalid_argument("crop: the region must not be empty");
  const int channels = in.channels();
  Image out = blank_like(in, region.width, region.height);
  const int x0 = std::max(region.left, 0), x1 = std::min(region.left + region.width, in.width);
  if (x0 >= x1) return out;
  for (int y = std::max(region.top, 0); y < std::min(region.top + region.height, in.height); ++y)
    std::copy_n(
        &in.pixels[(std::size_t(y) * in.width + x0) * channels], (x1 - x0) * channels,
        &out.pixels[(std::size_t(y - region.top) * region.width + (x0 - region.left)) * channels]);
  return out;
}

}  // namespace fmloc
