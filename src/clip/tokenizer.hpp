#pragma once
// CLIP's byte-level BPE tokenizer, exactly as openai's clip/simple_tokenizer.py encodes, with ftfy
// taken as the identity (as in the reference data): html.unescape twice and strip, collapse \s runs
// to one space, strip, str.lower, split with CLIP's regex, then BPE each piece's UTF-8 bytes.
// Input is UTF-8; each invalid byte sequence becomes U+FFFD, as bytes.decode("utf-8", "replace")
// would give (one U+FFFD per maximal invalid subsequence).
#include <array>
#include <cstdint>
#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

namespace fmloc {

class Tokenizer {
 public:
  // CLIP's bpe_simple_vocab_16e6.txt.gz: merges are lines 1..48894 of the decompressed text.
  static Tokenizer from_bpe_file(const std::filesystem::path& gz);
  // Hugging Face CLIPTokenizer's vocab.json and merges.txt, read as CLIPTokenizer reads them.
  static Tokenizer from_hf_files(const std::filesystem::path& vocab_json,
                                 const std::filesystem::path& merges_txt);

  // [sot] + the BPE ids of text + [eot]; no padding, no truncation. Safe to call concurrently.
  // With max_tokens it stops once it has more than that many ids (the end token may then be
  // missing): fit_to_context(encode(t, n), n) is fit_to_context(encode(t), n), without the work.
  std::vector<std::int32_t> encode(std::string_view text, std::size_t max_tokens = SIZE_MAX) const;

  // BPE is quadratic in a piece's length: a longer piece (a run of 200,000 letters) is cut into
  // pieces of this many bytes first, each BPE'd on its own. Words are far shorter.
  static constexpr std::size_t kMaxBpePiece = 256;

  std::int32_t sot_id() const { return sot_id_; }
  std::int32_t eot_id() const { return eot_id_; }
  std::size_t vocab_size() const { return vocab_size_; }

 private:
  struct Merge {
    std::int32_t rank, id;  // the merge's line order, and the id of the joined token
  };
  // merges[r] has rank r and is on line r + 2 of its file (1-based, after the header line).
  Tokenizer(const std::unordered_map<std::string_view, std::int32_t>& vocab, std::size_t vocab_size,
            std::span<const std::pair<std::string_view, std::string_view>> merges,
            const std::filesystem::path& vocab_file, const std::filesystem::path& merges_file);
  // end_of_word: the piece ends a word, so its last byte carries "</w>".
  void append_bpe(std::string_view piece, bool end_of_word, std::vector<std::int32_t>& ids) const;

  std::unordered_map<std::uint64_t, Merge> merges_;            // keyed on pair_key(left id, right id)
  std::array<std::int32_t, 256> byte_ids_{}, byte_end_ids_{};  // each byte's token, and with "</w>"
  std::int32_t sot_id_ = 0, eot_id_ = 0;
  std::size_t vocab_size_ = 0;
};

// The model input: exactly context_length ids, padded with 0; if ids is longer, its first
// context_length ids with the last one replaced by eot_id (openai's tokenize(truncate=True)).
std::vector<std::int32_t> fit_to_context(std::span<const std::int32_t> ids, int context_length,
                                         std::int32_t eot_id);

namespace detail {
// The steps of encode() before BPE, exposed for tests. clean_text gives the normalised, lowercased
// text (UTF-8); pretokenize splits it into the pieces that are BPE'd one by one.
std::string clean_text(std::string_view text);
std::vector<std::string> pretokenize(std::string_view text);
}  // namespace detail

}  // namespace fmloc
