// The CLIP tokenizer (clip/tokenizer.hpp). The first byte picks what the rest is:
//   0  a text: cleaned (UTF-8 decoding, html.unescape twice, whitespace, lowercase), pre-tokenized
//      and encoded with CLIP's own vocabulary; the ids must be in the vocabulary, framed by the
//      start and end tokens, and encoding with a token limit must give what truncation gives
//   1  Hugging Face vocab.json, a NUL byte, merges.txt
//   2  a gzip file in place of bpe_simple_vocab_16e6.txt.gz
//   3  the text of such a file, which the target gzips
// A tokenizer needs exactly 48894 merges, more than an input holds: in 1 and 3 the merges given
// are followed by copies of the last one up to that count, so that the vocabulary and merges the
// fuzzer writes are loaded and encoded with.
#include <zlib.h>

#include <algorithm>
#include <string>
#include <string_view>

#include "clip/tokenizer.hpp"
#include "fuzz_support.hpp"
#include "io/text.hpp"

namespace {

using fmloc::Tokenizer;

constexpr std::size_t kMergeLines = 1 + 48894;  // the header line, then the merges

const Tokenizer& clip_tokenizer() {
  static const Tokenizer tokenizer = Tokenizer::from_bpe_file(FMLOC_FUZZ_BPE_FILE);
  return tokenizer;
}

// text with its last line (cut to 64 bytes) repeated until it has kMergeLines lines.
std::string padded_merges(std::string_view text) {
  std::string out(text);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  std::size_t lines = 1 + static_cast<std::size_t>(std::count(out.begin(), out.end(), '\n'));
  const std::size_t last = out.rfind('\n');
  const std::string repeat = "\n" + out.substr(last == std::string::npos ? 0 : last + 1, 64);
  out.reserve(out.size() + (kMergeLines - std::min(lines, kMergeLines)) * repeat.size() + 1);
  for (; lines < kMergeLines; ++lines) out += repeat;
  return out + "\n";
}

std::filesystem::path gzip(std::string_view text) {
  const auto path = fmloc::fuzz::scratch_dir() / "bpe.txt.gz";
  gzFile file = gzopen(path.c_str(), "wb1");
  gzwrite(file, text.data(), static_cast<unsigned>(text.size()));
  gzclose(file);
  return path;
}

void check_encoding(const Tokenizer& tokenizer, std::string_view text) {
  const std::vector<std::int32_t> ids = tokenizer.encode(text);
  FUZZ_CHECK(ids.size() >= 2 && ids.front() == tokenizer.sot_id() && ids.back() == tokenizer.eot_id());
  for (const std::int32_t id : ids) FUZZ_CHECK(id >= 0 && static_cast<std::size_t>(id) < tokenizer.vocab_size());
  for (const int context : {1, 2, 5, 77}) {
    const auto whole = fmloc::fit_to_context(ids, context, tokenizer.eot_id());
    FUZZ_CHECK(fmloc::fit_to_context(tokenizer.encode(text, context), context, tokenizer.eot_id()) == whole);
  }
}

void encode_text(std::string_view text) {
  const std::string clean = fmloc::detail::clean_text(text);
  FUZZ_CHECK(fmloc::valid_utf8(clean) == clean);
  std::size_t pieces = 0;
  for (const std::string& piece : fmloc::detail::pretokenize(text)) {
    FUZZ_CHECK(!piece.empty() && clean.find(piece) != std::string::npos);
    pieces += piece.size();
  }
  FUZZ_CHECK(pieces <= clean.size());
  check_encoding(clip_tokenizer(), text);
}

// What the loaded tokenizers encode: words, digits, punctuation, a word past kMaxBpePiece.
const std::string kSample = "A photo of a dog &amp; 2 cats, don't!! " + std::string(300, 'x');

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  if (size == 0) return 0;
  const std::string_view payload = fuzz::as_text(data + 1, size - 1);
  return fuzz::run([&] {
    switch (data[0] % 4) {
      case 0: encode_text(payload); break;
      case 1: {
        const std::size_t nul = std::min(payload.find('\0'), payload.size());
        const auto vocab = fuzz::scratch_file("vocab.json", payload.substr(0, nul));
        const auto merges = fuzz::scratch_file("merges.txt", padded_merges(payload.substr(std::min(nul + 1, payload.size()))));
        check_encoding(Tokenizer::from_hf_files(vocab, merges), kSample);
        break;
      }
      case 2: check_encoding(Tokenizer::from_bpe_file(fuzz::scratch_file("bpe.txt.gz", payload)), kSample); break;
      case 3: check_encoding(Tokenizer::from_bpe_file(gzip(padded_merges(payload))), kSample); break;
    }
  });
}
