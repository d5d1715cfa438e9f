#pragma once
// An in-memory floating-point image with named channels, and its file forms: OpenEXR (the
// renderer's output and mg-compare's input) and an 8-bit sRGB PNG preview.
//
// Channels are planar: channels[i] holds width*height floats, row-major, row 0 at the top.
// "R", "G", "B" (and "A") are the colour; any other name ("direct.R", "layer", "estimates")
// is an extra channel carried along unchanged.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mg {

struct Image {
    int width = 0;
    int height = 0;
    std::vector<std::string> channelNames;
    std::vector<std::vector<float>> channels;
    std::vector<std::pair<std::string, std::string>> stringAttributes;

    Image() = default;
    Image(int w, int h) : width(w), height(h) {}

    size_t PixelCount() const { return size_t(width) * size_t(height); }
    // Index into channelNames/channels, or -1.
    int FindChannelIndex(const std::string &name) const;
    // nullptr when there is no such channel.
    const std::vector<float> *FindChannel(const std::string &name) const;
    std::vector<float> *FindChannel(const std::string &name);
    // Appends a channel of width*height copies of `fill`; throws std::invalid_argument when
    // the name is empty or already used (silently replacing one would hide a caller's bug).
    std::vector<float> &AddChannel(const std::string &name, float fill = 0.0f);
    // Adds or replaces a string attribute; FindAttribute returns nullptr when absent.
    void SetAttribute(const std::string &name, const std::string &value);
    const std::string *FindAttribute(const std::string &name) const;
};

// EXR ------------------------------------------------------------------------------------------

// Writes every channel as 32-bit FLOAT with ZIP compression and every string attribute as an
// EXR string attribute. The file is encoded in memory and written through AtomicOutputFile: it
// appears atomically ("<path>.tmp.<pid>" renamed into place, removed on any error), and "-",
// a device or a FIFO is written in place. EXR stores channels sorted by name, whatever order
// the Image has. Throws FormatError(path, ...) on any failure (a failed write at its offset),
// including an inconsistent Image or an attribute name OpenEXR reserves ("compression").
void WriteExr(const std::string &path, const Image &image);

// Reads the first part of any scanline or tiled EXR ("-" reads stdin, through MappedFile):
// every channel converted to float, every string attribute. Channel order: R, G, B, A (those
// present) first, then the rest by name.
// Corrupt, truncated or unsupported files (subsampled channels, absurd sizes) throw
// FormatError(path, kNoOffset, ...); OpenEXR's exceptions are translated, never let through.
Image ReadExr(const std::string &path);

// PNG and tone mapping ------------------------------------------------------------------------

// Writes 8-bit RGB (rgb8 holds w*h*3 bytes, row 0 at the top) atomically. Throws FormatError.
void WritePng(const std::string &path, int w, int h, const std::vector<uint8_t> &rgb8);

// The sRGB opto-electronic transfer function (IEC 61966-2-1) on [0,1].
float SrgbOetf(float linear);
// Clamps to [0,1], applies the OETF, rounds to nearest: 0 -> 0, 0.5 -> 188, 1 -> 255.
// NaN maps to 0, +Inf to 255.
uint8_t LinearToSrgb8(float linear);

// Tone operator of the --png preview: each of R, G, B is multiplied by `exposure`, clamped to
// [0,1] (no roll-off: what exceeds 1 burns out to white), then sRGB-encoded to 8 bits.
// Returns w*h*3 bytes. Throws std::invalid_argument when R, G or B is missing.
std::vector<uint8_t> ToneMapSrgb(const Image &image, float exposure = 1.0f);

// The automatic exposure: the factor that maps the 99th percentile of finite pixel luminance
// (Rec. 709 weights) to 1, so a few fireflies do not darken the whole preview. Returns 1 when
// that percentile is not positive (a black image). Pass the result to ToneMapSrgb.
float AutoExposure(const Image &image);

}  // namespace mg
