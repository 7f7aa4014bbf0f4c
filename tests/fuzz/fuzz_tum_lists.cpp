// libFuzzer harness: the TUM folder list parser (rgb.txt + depth.txt association, or an
// associations file) behind `--source tum:DIR`. Input: first byte selects the layout (even:
// associations.txt holds the rest; odd: the rest is rgb.txt, then a NUL, then depth.txt).
// Contract checked: opening either succeeds or throws SourceError; the frames it lists load or
// come back as kBadFrame; nothing else escapes.
#include "drivers/frame_source.hpp"
#include "fuzz_common.hpp"

#include <cstring>

using namespace rgbdvo;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::maybeWriteSeeds({
      std::string("\x00", 1) + "1305031102.175304 rgb/1305031102.175304.png 1305031102.160407 depth/1305031102.160407.png\n",
      std::string("\x00", 1) + "# comment\n1 rgb/a.png 1.01 depth/a.png\n2 rgb/b.png 2.0 depth/b.png\n",
      std::string("\x00", 1) + "1 depth/a.png 1 rgb/a.png\n",
      std::string("\x00", 1) + "\xEF\xBB\xBF" "1,rgb/a.png,1,depth/a.png\r\n",
      std::string("\x00", 1) + "2 rgb/a.png 2 depth/a.png\n1 rgb/b.png 1 depth/b.png\n",
      std::string("\x00", 1) + "nan rgb/a.png inf depth/a.png\n1e999 x 1 y\n",
      std::string("\x01", 1) + "# color images\n1.0 rgb/1.png\n2.0 rgb/2.png\n" + std::string(1, '\0') +
          "# depth maps\n1.01 depth/1.png\n2.02 depth/2.png\n",
      std::string("\x01", 1) + "1.0 rgb/1.png\n1.0 rgb/2.png\n" + std::string(1, '\0') + "5 depth/1.png\n",
      std::string("\x01", 1) + "1.0 /abs/rgb.png\n" + std::string(1, '\0') + "1.0 ../../depth.png\n",
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size > 1 << 16) return 0;
  const std::filesystem::path dir = fuzz::scratch() / "tum";
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::filesystem::create_directories(dir);
  const char* body = reinterpret_cast<const char*>(data + 1);
  const size_t n = size - 1;
  if ((data[0] & 1) == 0) {
    fuzz::writeBytes(dir / "associations.txt", body, n);
  } else {
    const void* nul = std::memchr(body, '\0', n);
    const size_t split = nul ? static_cast<size_t>(static_cast<const char*>(nul) - body) : n;
    fuzz::writeBytes(dir / "rgb.txt", body, split);
    fuzz::writeBytes(dir / "depth.txt", body + std::min(n, split + 1), n - std::min(n, split + 1));
  }
  try {
    std::unique_ptr<FrameSource> src = openSource("tum:" + dir.string());
    for (int i = 0; i < 4; ++i) {
      const SourceItem it = src->next();
      if (it.kind == SourceItem::Kind::kEnd) break;
      if (it.kind == SourceItem::Kind::kBadFrame && it.error.empty()) std::abort();  // a reason is promised
    }
  } catch (const SourceError& e) {
    if (!*e.what()) std::abort();
  }
  return 0;
}
