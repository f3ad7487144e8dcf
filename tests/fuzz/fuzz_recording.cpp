// libFuzzer target: the recording reader (nodes/record). Any file is either read to its end or
// refused with a RecordingError naming the event; anything else is a bug.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/pom-fuzz-recording-" + std::to_string(::getpid()) + ".lcm";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size > 0) std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    pom::node::RecordingReader r(path);
    pom::node::RecordedEvent e;
    for (int i = 0; i < 100000 && r.next(e); ++i) {
    }
  } catch (const pom::node::RecordingError&) {
  }
  std::remove(path.c_str());
  return 0;
}
