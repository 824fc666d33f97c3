#include "clip/tokenizer.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "fmloc/core.hpp"
#include "io/safetensors.hpp"
#include "test_support.hpp"

namespace fmloc {
namespace {

using test::TempDir;
using Ids = std::vector<std::int32_t>;
using Pieces = std::vector<std::string>;

std::filesystem::path bpe_file() { return test::repo_data_dir() / "bpe_simple_vocab_16e6.txt.gz"; }
std::filesystem::path tiny_a() { return test::clip_testdata() / "tiny-a"; }

const Tokenizer& bpe_tokenizer() {
  static const Tokenizer tokenizer = Tokenizer::from_bpe_file(bpe_file());
  return tokenizer;
}

const Tokenizer& hf_tokenizer() {
  static const Tokenizer tokenizer =
      Tokenizer::from_hf_files(tiny_a() / "vocab.json", tiny_a() / "merges.txt");
  return tokenizer;
}

nlohmann::json read_json(const std::filesystem::path& path) { return nlohmann::json::parse(read_file(path)); }

using test::error_of;

void write_gzip(const std::filesystem::path& path, const std::string& text) {
  gzFile file = gzopen(path.c_str(), "wb");
  ASSERT_NE(file, nullptr);
  ASSERT_EQ(gzwrite(file, text.data(), static_cast<unsigned>(text.size())), static_cast<int>(text.size()));
  ASSERT_EQ(gzclose(file), Z_OK);
}

// The decompressed BPE file, for variants of it.
std::string bpe_text() {
  std::string text;
  gzFile file = gzopen(bpe_file().c_str(), "rb");
  char buffer[1 << 16];
  for (int n; (n = gzread(file, buffer, sizeof buffer)) > 0;) text.append(buffer, n);
  gzclose(file);
  return text;
}

// The first line_count lines of text, each with its '\n'.
std::string first_lines(const std::string& text, std::size_t line_count) {
  std::size_t end = 0;
  for (std::size_t i = 0; i < line_count; ++i) end = text.find('\n', end) + 1;
  return text.substr(0, end);
}

TEST(TokenizerReference, BothFileFormatsGiveEveryReferenceEncoding) {
  const auto cases = read_json(test::clip_testdata() / "tokenizer_reference.json").at("cases");
  ASSERT_EQ(cases.size(), 67u);
  for (const auto& c : cases) {
    const auto text = c.at("text").get<std::string>();
    const auto ids = c.at("ids").get<Ids>();
    EXPECT_EQ(bpe_tokenizer().encode(text), ids) << text;
    EXPECT_EQ(hf_tokenizer().encode(text), ids) << text;
  }
}

TEST(TokenizerReference, SpecialTokensAndVocabularySize) {
  for (const Tokenizer* t : {&bpe_tokenizer(), &hf_tokenizer()}) {
    EXPECT_EQ(t->sot_id(), 49406);
    EXPECT_EQ(t->eot_id(), 49407);
    EXPECT_EQ(t->vocab_size(), 49408u);
  }
  EXPECT_EQ(bpe_tokenizer().encode("hello <|endoftext|> world"), (Ids{49406, 3306, 49407, 1002, 49407}));
}

TEST(TokenizerReference, ModelInputIdsOfTinyA) {
  const auto texts = read_json(tiny_a() / "reference.json").at("texts");
  const SafetensorsFile reference(tiny_a() / "reference.safetensors");
  const auto input_ids = reference.to_i64(reference.at("text.input_ids"));  // [10, 77], padded with 0
  ASSERT_EQ(texts.size(), 10u);
  ASSERT_EQ(input_ids.size(), 10u * 77);
  for (std::size_t i = 0; i < texts.size(); ++i) {
    const auto& t = texts[i];
    const Ids ids = bpe_tokenizer().encode(t.at("text").get<std::string>());
    EXPECT_EQ(ids.size(), t.at("num_tokens_untruncated").get<std::size_t>()) << i;
    const Ids model_input = fit_to_context(ids, 77, bpe_tokenizer().eot_id());
    EXPECT_EQ(model_input, Ids(input_ids.begin() + i * 77, input_ids.begin() + (i + 1) * 77)) << i;
    const auto unpadded = t.at("input_ids_unpadded").get<Ids>();
    if (t.at("truncated").get<bool>()) {
      EXPECT_EQ(model_input, unpadded) << i;
    } else {
      EXPECT_EQ(ids, unpadded) << i;
    }
  }
  EXPECT_TRUE(texts[4].at("truncated").get<bool>());
}

TEST(TokenizerFitToContext, PadsWithZeroAndTruncatesToEot) {
  const Ids short_ids = bpe_tokenizer().encode("a photo of a chair");
  Ids expected = short_ids;
  expected.resize(77, 0);
  EXPECT_EQ(fit_to_context(short_ids, 77, 49407), expected);

  Ids exact(77, 320);
  exact.front() = 49406;
  exact.back() = 49407;
  EXPECT_EQ(fit_to_context(exact, 77, 49407), exact);

  Ids long_ids(96);
  for (std::size_t i = 0; i < long_ids.size(); ++i) long_ids[i] = static_cast<std::int32_t>(1000 + i);
  const Ids fitted = fit_to_context(long_ids, 77, 49407);
  ASSERT_EQ(fitted.size(), 77u);
  EXPECT_EQ(Ids(fitted.begin(), fitted.end() - 1), Ids(long_ids.begin(), long_ids.begin() + 76));
  EXPECT_EQ(fitted.back(), 49407);

  EXPECT_THROW(fit_to_context(short_ids, 0, 49407), Error);
}

TEST(TokenizerPretokenize, LettersStayTogetherAndDigitsSplit) {
  using detail::pretokenize;
  EXPECT_EQ(pretokenize("naïve café Ärger"), (Pieces{"naïve", "café", "ärger"}));
  EXPECT_EQ(pretokenize("東京タワー москва ΑΘΗΝΑ"), (Pieces{"東京タワー", "москва", "αθηνα"}));
  EXPECT_EQ(pretokenize("x٣4²① ١٢٣"), (Pieces{"x", "٣", "4", "²", "①", "١", "٢", "٣"}));
  EXPECT_EQ(pretokenize("12٣x"), (Pieces{"1", "2", "٣", "x"}));
  EXPECT_EQ(pretokenize("it's DON'T"), (Pieces{"it", "'s", "don", "'t"}));
  EXPECT_EQ(pretokenize("hello<|endoftext|>!<|endoftext|>"),
            (Pieces{"hello", "<|endoftext|>", "!<|", "endoftext", "|>"}));
  // 'İ' lowercases to 'i' + U+0307, a combining mark that is neither a letter nor a digit.
  EXPECT_EQ(pretokenize("İstanbul"), (Pieces{"i", "\u0307", "stanbul"}));
  // U+001C is str.isspace() but not the regex's \s: it stays, as a piece of its own.
  EXPECT_EQ(pretokenize("a \x1c b"), (Pieces{"a", "\x1c", "b"}));
  // Python's `regex` with IGNORECASE matches U+0345 with none of the classes: it is dropped.
  EXPECT_EQ(pretokenize("a\u0345b"), (Pieces{"a", "b"}));
  EXPECT_EQ(pretokenize(" \t\r\n "), Pieces{});
}

TEST(TokenizerCleanText, LowercasesAsPython) {
  using detail::clean_text;
  EXPECT_EQ(clean_text("ÄÖÜ"), "äöü");
  EXPECT_EQ(clean_text("ΣΑΣ ὈΔΥΣΣΕΎΣ"), "σας ὀδυσσεύς");  // final sigma
  EXPECT_EQ(clean_text("Σ"), "σ");
  EXPECT_EQ(clean_text("ΑΣ."), "ας.");
  EXPECT_EQ(clean_text("İ"), "i\u0307");
}

TEST(TokenizerCleanText, UnescapesHtmlTwiceAsPython) {
  using detail::clean_text;
  EXPECT_EQ(clean_text("&amp;amp;"), "&");
  EXPECT_EQ(clean_text("&notit;"), "¬it;");  // longest entity prefix valid without ';'
  EXPECT_EQ(clean_text("&notin;"), "∉");
  EXPECT_EQ(clean_text("&amp"), "&");
  EXPECT_EQ(clean_text("&ampx"), "&x");
  EXPECT_EQ(clean_text("&lt;b&gt"), "<b>");
  EXPECT_EQ(clean_text("&#39;&#x27;"), "''");
  EXPECT_EQ(clean_text("&#65&#x41;&#X61"), "aaa");
  EXPECT_EQ(clean_text("&#0;"), "\uFFFD");
  EXPECT_EQ(clean_text("&#x110000;"), "\uFFFD");
  EXPECT_EQ(clean_text("&#xD800;"), "\uFFFD");
  EXPECT_EQ(clean_text("&#9999999999999;"), "\uFFFD");
  EXPECT_EQ(clean_text("&#128;"), "€");  // html's Windows-1252 replacements
  EXPECT_EQ(clean_text("&#1;x"), "x");   // invalid code points vanish
  EXPECT_EQ(clean_text("&# &#x; &;"), "&# &#x; &;");
  EXPECT_EQ(clean_text("&abcdefghijklmnopqrstuvwxyz0123456789;"), "&abcdefghijklmnopqrstuvwxyz0123456789;");
}

TEST(TokenizerCleanText, CollapsesUnicodeWhitespace) {
  using detail::clean_text;
  EXPECT_EQ(clean_text("\u3000 a\u00a0\u3000b\u2028 c\u0085d \u00a0"), "a b c d");
  EXPECT_EQ(clean_text("multiple    spaces\tand\r\na newline  "), "multiple spaces and a newline");
}

TEST(TokenizerCleanText, InvalidUtf8BecomesReplacementCharacters) {
  // As bytes.decode("utf-8", "replace"): one U+FFFD per maximal invalid subsequence.
  const std::string bytes = std::string("a\xff") + "b\xe2\x82" + "c\xed\xa0\x80" + "d\xf0\x9f\x98\x80";
  EXPECT_EQ(detail::clean_text(bytes), "a\uFFFDb\uFFFDc\uFFFD\uFFFD\uFFFDd\U0001F600");
}

TEST(TokenizerEncode, NonAsciiMatchesSimpleTokenizer) {
  // Computed with simple_tokenizer.py (ftfy as the identity), like the reference data.
  const std::pair<const char*, Ids> cases[] = {
      {"café ΣΑΣ 東京 ١٢٣",
       {49406, 15304, 139, 225, 138, 109, 139, 480, 48338, 21078, 361, 149, 350, 149, 351, 149, 352, 49407}},
      {"Grüße aus München!", {49406, 709, 6522, 127, 253, 324, 7630, 41235, 8983, 256, 49407}},
      {"İstanbul", {49406, 328, 16384, 11231, 49407}},
      {"naïve\u00a0résumé", {49406, 1097, 35689, 563, 29106, 7054, 4166, 49407}},
  };
  for (const auto& [text, ids] : cases) {
    EXPECT_EQ(bpe_tokenizer().encode(text), ids) << text;
    EXPECT_EQ(hf_tokenizer().encode(text), ids) << text;
  }
}

TEST(TokenizerEncode, ConcurrentCallsAgree) {
  const auto cases = read_json(test::clip_testdata() / "tokenizer_reference.json").at("cases");
  std::vector<std::thread> threads;
  std::vector<int> mismatches(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 5; ++round) {
        for (const auto& c : cases) {
          if (bpe_tokenizer().encode(c.at("text").get<std::string>()) != c.at("ids").get<Ids>()) {
            ++mismatches[t];
          }
        }
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(mismatches, std::vector<int>(4, 0));
}

TEST(TokenizerErrors, BpeFileProblemsNameTheFile) {
  TempDir dir;
  const auto missing = dir / "missing.txt.gz";
  EXPECT_NE(error_of([&] { Tokenizer::from_bpe_file(missing); }).find(missing.string() + ": cannot open"),
            std::string::npos);

  test::write_bytes(dir / "plain.gz", "\"bpe_simple_vocab_16e6.txt#version: 0.2\ni n\n");
  EXPECT_EQ(error_of([&] { Tokenizer::from_bpe_file(dir / "plain.gz"); }),
            (dir / "plain.gz").string() + ": not a gzip file");

  std::string corrupt = read_file(bpe_file()).substr(0, 10);  // a real gzip header
  corrupt += std::string(4000, '\xA5');
  test::write_bytes(dir / "corrupt.gz", corrupt);
  EXPECT_NE(error_of([&] { Tokenizer::from_bpe_file(dir / "corrupt.gz"); }).find("corrupt.gz: bad gzip data"),
            std::string::npos);

  const std::string compressed = read_file(bpe_file());
  test::write_bytes(dir / "cut.gz", compressed.substr(0, 100000));
  EXPECT_NE(error_of([&] { Tokenizer::from_bpe_file(dir / "cut.gz"); }).find("cut.gz: bad gzip data"),
            std::string::npos);

  const std::string text = bpe_text();
  write_gzip(dir / "short.gz", first_lines(text, 1000));
  EXPECT_EQ(error_of([&] { Tokenizer::from_bpe_file(dir / "short.gz"); }),
            (dir / "short.gz").string() + ": has 1000 merge lines, CLIP's vocabulary needs 48894");

  std::string malformed = first_lines(text, 1 + 48894);
  malformed.insert(first_lines(text, 3).size(), "a b c\n");
  write_gzip(dir / "malformed.gz", malformed);
  EXPECT_EQ(error_of([&] { Tokenizer::from_bpe_file(dir / "malformed.gz"); }),
            (dir / "malformed.gz").string() + ": line 4: malformed merge \"a b c\" (expected two tokens)");
}

TEST(TokenizerErrors, HuggingFaceFileProblemsNameTheFile) {
  TempDir dir;
  const auto vocab = tiny_a() / "vocab.json", merges = tiny_a() / "merges.txt";
  auto load = [&](const std::filesystem::path& v, const std::filesystem::path& m) {
    return error_of([&] { Tokenizer::from_hf_files(v, m); });
  };
  EXPECT_NE(load(dir / "vocab.json", merges).find("vocab.json: cannot open"), std::string::npos);
  EXPECT_NE(load(vocab, dir / "merges.txt").find("merges.txt: cannot open"), std::string::npos);

  auto write_vocab = [&](const nlohmann::json& json) {
    test::write_bytes(dir / "vocab.json", json.dump());
    return dir / "vocab.json";
  };
  const auto bad = dir / "vocab.json";
  test::write_bytes(bad, "{\"a\": 0,");
  EXPECT_NE(load(bad, merges).find(bad.string() + ": invalid JSON"), std::string::npos);
  EXPECT_EQ(load(write_vocab(nlohmann::json::array({1, 2})), merges),
            bad.string() + ": not a JSON object of token ids");

  const nlohmann::json real = read_json(vocab);
  nlohmann::json no_eot = real;
  no_eot.erase("<|endoftext|>");
  EXPECT_EQ(load(write_vocab(no_eot), merges), bad.string() + ": no token \"<|endoftext|>\"");

  nlohmann::json repeated = real;
  repeated["<|endoftext|>"] = 0;
  EXPECT_NE(load(write_vocab(repeated), merges).find("the ids must be 0..49407, each once"),
            std::string::npos);
  nlohmann::json text_id = real;
  text_id["<|endoftext|>"] = "49407";
  EXPECT_NE(load(write_vocab(text_id), merges).find("token \"<|endoftext|>\" has id \"49407\""),
            std::string::npos);

  nlohmann::json renamed = real;  // "in", made by the first merge "i n", under another name
  renamed["not-in"] = renamed.at("in");
  renamed.erase("in");
  EXPECT_EQ(load(write_vocab(renamed), merges),
            merges.string() + ": line 2: merge \"i n\" uses or makes \"in\", which is not in the vocabulary");

  const std::string merge_text = read_file(merges);
  test::write_bytes(dir / "merges.txt", first_lines(merge_text, 101));
  EXPECT_EQ(load(vocab, dir / "merges.txt"),
            (dir / "merges.txt").string() + ": has 100 merge lines, CLIP's vocabulary needs 48894");
}

}  // namespace
}  // namespace fmloc
