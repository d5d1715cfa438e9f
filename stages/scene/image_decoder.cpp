#include "stages/scene/image_decoder.h"

#include <png.h>
// jpeglib.h needs FILE and size_t declared first.
#include <jpeglib.h>

#include <csetjmp>
#include <cstdio>
#include <cstring>

namespace mg {

namespace {

constexpr uint8_t kPngMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
constexpr uint8_t kJpegMagic[3] = {0xFF, 0xD8, 0xFF};

// The fixed limit, then the caller's: both before any pixel memory exists.
void Admit(const ImageInfo &info, const std::function<void(const ImageInfo &)> &admit) {
    if (info.width == 0 || info.height == 0) throw ImageError(info.type + ": zero width or height");
    if (info.DecodedBytes() > kMaxDecodedImageBytes)
        throw ImageError(info.Describe() + " = " + std::to_string(info.DecodedBytes()) +
                         " bytes decoded, above the limit of " +
                         std::to_string(kMaxDecodedImageBytes) + " bytes");
    if (admit) admit(info);
}

// ---- PNG: libpng's simplified API (it keeps its own setjmp inside) ----

DecodedImage DecodePng(const uint8_t *data, size_t size,
                       const std::function<void(const ImageInfo &)> &admit) {
    png_image image;
    std::memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
    // Frees libpng's state on every path out (a throwing admit() included).
    struct Release {
        png_image *image;
        ~Release() { png_image_free(image); }
    } release{&image};
    if (!png_image_begin_read_from_memory(&image, data, size))
        throw ImageError(std::string("PNG: ") + image.message);
    DecodedImage out;
    out.info.type = "PNG";
    out.info.width = image.width;
    out.info.height = image.height;
    const bool colour = image.format & PNG_FORMAT_FLAG_COLOR,
               alpha = image.format & PNG_FORMAT_FLAG_ALPHA;
    out.info.channels = (colour ? 3 : 1) + (alpha ? 1 : 0);
    Admit(out.info, admit);
    // 8-bit sRGB output (palettes expanded, 16-bit reduced), channels as stored.
    static const uint32_t kFormats[] = {PNG_FORMAT_GRAY, PNG_FORMAT_GA, PNG_FORMAT_RGB,
                                        PNG_FORMAT_RGBA};
    image.format = kFormats[out.info.channels - 1];
    out.pixels.resize(size_t(out.info.DecodedBytes()));
    if (!png_image_finish_read(&image, nullptr, out.pixels.data(), 0, nullptr))
        throw ImageError(std::string("PNG: ") + image.message);
    if (image.warning_or_error & PNG_IMAGE_ERROR)
        throw ImageError(std::string("PNG: ") + image.message);
    return out;
}

// ---- JPEG: libjpeg-turbo; errors longjmp back, so the calls live in a frame without C++
// objects and report through JpegJob ----

struct JpegErrors {
    jpeg_error_mgr mgr;
    std::jmp_buf jump;
    char message[JMSG_LENGTH_MAX];
};

[[noreturn]] void JpegFail(j_common_ptr c) {
    auto *e = reinterpret_cast<JpegErrors *>(c->err);
    (*c->err->format_message)(c, e->message);
    std::longjmp(e->jump, 1);
}

void JpegMessage(j_common_ptr c, int level) {
    if (level < 0) JpegFail(c);  // a warning means damaged data: refuse rather than guess
}

void JpegScanLimit(j_common_ptr c) {
    auto *d = reinterpret_cast<j_decompress_ptr>(c);
    if (d->input_scan_number > kMaxJpegScans) {
        auto *e = reinterpret_cast<JpegErrors *>(c->err);
        std::snprintf(e->message, sizeof e->message, "more than %d progressive scans",
                      kMaxJpegScans);
        std::longjmp(e->jump, 1);
    }
}

struct JpegJob {
    const uint8_t *data;
    size_t size;
    const std::function<void(const ImageInfo &)> *admit;
    DecodedImage *out;
    std::string error;  // set on failure
};

// Runs the C++ steps (admit, allocation) between libjpeg calls, catching what they throw.
template <typename F>
bool Guarded(JpegJob *job, F &&f) {
    try {
        f();
        return true;
    } catch (const std::exception &e) {
        job->error = e.what();
    } catch (...) {
        job->error = "unknown error";
    }
    return false;
}

bool DecodeJpegInto(JpegJob *job) {
    jpeg_decompress_struct cinfo;
    JpegErrors errors;
    jpeg_progress_mgr progress;
    std::memset(&cinfo, 0, sizeof cinfo);
    std::memset(&progress, 0, sizeof progress);
    cinfo.err = jpeg_std_error(&errors.mgr);
    errors.mgr.error_exit = JpegFail;
    errors.mgr.emit_message = JpegMessage;
    errors.message[0] = 0;
    if (setjmp(errors.jump)) {
        jpeg_destroy_decompress(&cinfo);
        job->error = std::string("JPEG: ") + errors.message;
        return false;
    }
    jpeg_create_decompress(&cinfo);
    progress.progress_monitor = JpegScanLimit;
    cinfo.progress = &progress;
    jpeg_mem_src(&cinfo, job->data, static_cast<unsigned long>(job->size));
    jpeg_read_header(&cinfo, TRUE);
    ImageInfo &info = job->out->info;
    info.type = "JPEG";
    info.width = cinfo.image_width;
    info.height = cinfo.image_height;
    if (cinfo.jpeg_color_space == JCS_GRAYSCALE && cinfo.num_components == 1) {
        cinfo.out_color_space = JCS_GRAYSCALE;
        info.channels = 1;
    } else if ((cinfo.jpeg_color_space == JCS_YCbCr || cinfo.jpeg_color_space == JCS_RGB) &&
               cinfo.num_components == 3) {
        cinfo.out_color_space = JCS_RGB;
        info.channels = 3;
    } else {
        jpeg_destroy_decompress(&cinfo);
        job->error = "JPEG: colour space " + std::to_string(int(cinfo.jpeg_color_space)) +
                     " with " + std::to_string(cinfo.num_components) +
                     " components is not read (grey, RGB and YCbCr are)";
        return false;
    }
    if (!Guarded(job, [&] { Admit(info, *job->admit); })) {
        jpeg_destroy_decompress(&cinfo);
        return false;
    }
    // libjpeg's own buffers (a progressive image keeps ~2 bytes per sample of coefficients)
    // stay within twice the decoded size plus room for the tables.
    cinfo.mem->max_memory_to_use = long(2 * info.DecodedBytes() + (16u << 20));
    jpeg_start_decompress(&cinfo);
    if (cinfo.output_width != info.width || cinfo.output_height != info.height ||
        cinfo.output_components != info.channels ||
        !Guarded(job, [&] { job->out->pixels.resize(size_t(info.DecodedBytes())); })) {
        if (job->error.empty()) job->error = "JPEG: unexpected output size";
        jpeg_destroy_decompress(&cinfo);
        return false;
    }
    const size_t stride = size_t(info.width) * size_t(info.channels);
    while (cinfo.output_scanline < cinfo.output_height) {
        JSAMPROW row = job->out->pixels.data() + size_t(cinfo.output_scanline) * stride;
        if (jpeg_read_scanlines(&cinfo, &row, 1) != 1) {
            jpeg_destroy_decompress(&cinfo);
            job->error = "JPEG: no progress reading scanlines";
            return false;
        }
    }
    jpeg_finish_decompress(&cinfo);
    jpeg_destroy_decompress(&cinfo);
    return true;
}

}  // namespace

std::string ImageInfo::Describe() const {
    return type + " " + std::to_string(width) + " x " + std::to_string(height) + " x " +
           std::to_string(channels);
}

std::string ImageType(const uint8_t *data, size_t size) {
    if (size >= sizeof kPngMagic && std::memcmp(data, kPngMagic, sizeof kPngMagic) == 0)
        return "PNG";
    if (size >= sizeof kJpegMagic && std::memcmp(data, kJpegMagic, sizeof kJpegMagic) == 0)
        return "JPEG";
    return "";
}

DecodedImage DecodeImage(const uint8_t *data, size_t size,
                         const std::function<void(const ImageInfo &)> &admit) {
    const std::string type = ImageType(data, size);
    if (type == "PNG") return DecodePng(data, size, admit);
    if (type != "JPEG") throw ImageError("not a PNG or JPEG image (no other image type is read)");
    DecodedImage out;
    JpegJob job{data, size, &admit, &out, {}};
    if (!DecodeJpegInto(&job)) throw ImageError(job.error);
    return out;
}

}  // namespace mg
