// .ini files (io/ini.hpp) and the Patch-NetVLAD configurations read from them
// (fmloc/patchnetvlad.hpp). Every key listed comes back lower-cased and has a value (or an
// interpolation error); a configuration that reads passes its own check.
#include <algorithm>

#include "fmloc/patchnetvlad.hpp"
#include "fuzz_support.hpp"
#include "io/ini.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmloc;
  const std::string_view text = fuzz::as_text(data, size);
  fuzz::run([&] {
    const IniFile ini(text, "fuzz.ini");
    for (const std::string& section : ini.sections()) {
      FUZZ_CHECK(ini.has_section(section));
      for (const std::string& key : ini.keys(section)) {
        FUZZ_CHECK(std::ranges::none_of(key, [](char c) { return c >= 'A' && c <= 'Z'; }));
        fuzz::run([&] { FUZZ_CHECK(ini.get(section, key).has_value()); });  // or a bad interpolation
      }
    }
  });
  return fuzz::run([&] {
    const PatchNetVladConfig config = read_patchnetvlad_config(fuzz::scratch_file("config.ini", text));
    config.check();
  });
}
