// libFuzzer target: the YAML configuration readers. Any text is either a configuration or an
// InputError naming what is wrong; anything else escaping (a yaml-cpp exception, a crash, a
// sanitizer report) is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "pom/memory/config.hpp"
#include "pom/memory/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)pom::updater_config_from_yaml(text, "<fuzz>");
  } catch (const pom::InputError&) {
  }
  try {
    (void)pom::text_encoder_config_from_yaml(text, "<fuzz>");
  } catch (const pom::InputError&) {
  }
  return 0;
}
