// fmloc serve's own request parsing (src/serve/request.hpp). The first byte picks what the rest is:
//   q  a query string (name=value&...) for POST /v1/localize
//   j  the JSON body of POST /v1/trajectories
//   p  a percent-encoded path segment        s  a frame's seq
// (another first byte picks by its value modulo 4). Refusals are BadRequest (an fmloc::Error); what
// is accepted must pass the options' own check, and a decoded segment has no NUL.
#include <string>

#include "fuzz_support.hpp"
#include "serve/request.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const char kind = "qjps"[(data[0] == 'q' ? 0 : data[0] == 'j' ? 1 : data[0] == 'p' ? 2 : data[0] == 's' ? 3 : data[0] % 4)];
  const std::string_view text = fmloc::fuzz::as_text(data + 1, size - 1);
  return fmloc::fuzz::run([&] {
    using namespace fmloc::serve;
    switch (kind) {
      case 'q': {
        Parameters parameters;
        for (std::size_t at = 0; at <= text.size();) {
          std::size_t end = text.find('&', at);
          if (end == std::string_view::npos) end = text.size();
          const std::string_view pair = text.substr(at, end - at);
          const std::size_t equals = pair.find('=');
          parameters.emplace_back(std::string(pair.substr(0, equals)),
                                  equals == std::string_view::npos ? "" : std::string(pair.substr(equals + 1)));
          at = end + 1;
        }
        with_parameters({}, parameters).check();
        break;
      }
      case 'j': parse_trajectory_request(text, fmloc::MatchMode::Semantic).options.check(); break;
      case 'p':
        if (const auto decoded = percent_decode(text)) FUZZ_CHECK(decoded->find('\0') == std::string::npos);
        break;
      default: FUZZ_CHECK(parse_seq(text) < 1'000'000'000'000'000'000ull);
    }
  });
}
