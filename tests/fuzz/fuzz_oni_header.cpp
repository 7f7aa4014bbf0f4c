// libFuzzer harness: the .oni header reader that explains why OpenNI2 refused a recording.
// Contract checked: any bytes give one printable line (it is printed in an error message).
#include "drivers/openni2/openni2_source.hpp"
#include "fuzz_common.hpp"

#include <cctype>

using namespace rgbdvo;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::string ok("NI10\x01\x00\x00\x00", 8);
  ok += std::string("\x40\x42\x0f\x00\x00\x00\x00\x00", 8) + std::string(8, '\0');
  fuzz::maybeWriteSeeds({ok, std::string("NI10", 4) + std::string(20, '\0'), "NI1", "PK\x03\x04 not an oni",
                         std::string("NI10\xff\xff\xff\xff", 8) + std::string(16, '\xff'), ""});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string s = describeOniHeaderBytes(data, size);
  if (s.empty()) std::abort();
  for (char c : s)
    if (!std::isprint(static_cast<unsigned char>(c))) std::abort();
  return 0;
}
