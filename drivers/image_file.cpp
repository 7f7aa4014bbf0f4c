#include "drivers/image_file.hpp"

#include <opencv2/imgcodecs.hpp>
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

namespace rgbdvo {

namespace {

struct PngError {
  char message[160] = "";
};

void onPngError(png_structp png, png_const_charp msg) {
  auto* e = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(e->message, sizeof e->message, "%s", msg ? msg : "unknown libpng error");
  png_longjmp(png, 1);
}

// Warnings (an sRGB profile libpng knows to be wrong, a benign ancillary chunk) do not stop
// decoding, and cv::imread's libpng would have printed them: they are dropped.
void onPngWarning(png_structp, png_const_charp) {}

// The layout a PNG decodes to in one pass. `direct` layouts are decoded by libpng into the
// returned Mat with cv::imread's own transforms; the rest are checked by decoding into a scratch
// buffer and then given to cv::imread.
struct PngPlan {
  bool direct = false;
  int cv_type = 0;
};

// Everything between png_read_info and png_read_end: no object with a destructor lives in this
// frame, so the longjmp of onPngError skips nothing. `image` and `rows` belong to the caller.
bool decodePng(std::FILE* fp, ImageRead mode, cv::Mat& image, std::vector<png_bytep>& rows, PngError& err) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &err, onPngError, onPngWarning);
  if (png == nullptr) {
    std::snprintf(err.message, sizeof err.message, "libpng could not allocate its reader");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return false;
  }
  png_init_io(png, fp);
  png_read_info(png, info);
  const png_uint_32 w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int depth = png_get_bit_depth(png, info), colour = png_get_color_type(png, info);
  const bool trns = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
  PngPlan plan;
  if (mode == ImageRead::kColour && colour == PNG_COLOR_TYPE_RGB && depth == 8 && !trns) {
    plan = {true, CV_8UC3};
    png_set_bgr(png);
  } else if (mode == ImageRead::kUnchanged && colour == PNG_COLOR_TYPE_GRAY && depth == 16 && !trns) {
    plan = {true, CV_16UC1};
    png_set_swap(png);  // PNG samples are big-endian; the Mat holds them in host order
  } else if (mode == ImageRead::kUnchanged && colour == PNG_COLOR_TYPE_GRAY && depth == 8 && !trns) {
    plan = {true, CV_8UC1};
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  if (plan.direct)
    image.create(static_cast<int>(h), static_cast<int>(w), plan.cv_type);
  else
    image.create(static_cast<int>(h), static_cast<int>(png_get_rowbytes(png, info)), CV_8UC1);
  rows.resize(h);
  for (png_uint_32 y = 0; y < h; ++y) rows[y] = image.ptr<png_byte>(static_cast<int>(y));
  png_read_image(png, rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  if (!plan.direct) image.release();  // only checked: cv::imread converts it
  return true;
}

bool isPng(std::FILE* fp) {
  png_byte sig[8];
  const size_t n = std::fread(sig, 1, sizeof sig, fp);
  std::rewind(fp);
  return n == sizeof sig && png_sig_cmp(sig, 0, sizeof sig) == 0;
}

}  // namespace

cv::Mat readImageFile(const std::string& path, ImageRead mode, std::string* why) {
  const int flags = mode == ImageRead::kColour ? cv::IMREAD_COLOR : cv::IMREAD_UNCHANGED;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> fp(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!fp) {
    if (why) *why = std::string("cannot open: ") + std::strerror(errno);
    return {};
  }
  cv::Mat image;
  if (isPng(fp.get())) {
    std::vector<png_bytep> rows;
    PngError err;
    if (!decodePng(fp.get(), mode, image, rows, err)) {
      if (why) *why = std::string("corrupt PNG (libpng: ") + err.message + ")";
      return {};
    }
    if (!image.empty()) return image;
  }
  fp.reset();
  try {
    image = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    image.release();
  }
  if (image.empty() && why) *why = "cannot decode image (corrupt or not an image)";
  return image;
}

}  // namespace rgbdvo
