// EXR reading and writing through OpenEXR's C++ API (Imf::OutputFile / Imf::InputFile).
#include <Iex.h>
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "formats/common/format_error.h"
#include "formats/image/image.h"

namespace mg {

namespace {

// More than this many samples (pixels x channels) is taken as a corrupt header rather than
// allocated: 2^30 floats is 4 GiB, far beyond any image this project renders.
constexpr uint64_t kMaxSamples = uint64_t(1) << 30;

[[noreturn]] void Fail(const std::string &path, const std::string &what) {
    throw FormatError(path, FormatError::kNoOffset, what);
}

void CheckImage(const std::string &path, const Image &image) {
    if (image.width <= 0 || image.height <= 0)
        Fail(path, "cannot write an empty image (" + std::to_string(image.width) + "x" +
                       std::to_string(image.height) + ")");
    if (image.channelNames.size() != image.channels.size())
        Fail(path, "image has " + std::to_string(image.channelNames.size()) +
                       " channel names but " + std::to_string(image.channels.size()) + " channels");
    if (image.channels.empty()) Fail(path, "image has no channels");
    for (size_t i = 0; i < image.channels.size(); ++i) {
        const std::string &name = image.channelNames[i];
        if (name.empty()) Fail(path, "empty channel name");
        if (image.FindChannelIndex(name) != int(i)) Fail(path, "duplicate channel " + name);
        if (image.channels[i].size() != image.PixelCount())
            Fail(path, "channel " + name + " has " + std::to_string(image.channels[i].size()) +
                           " values, expected " + std::to_string(image.PixelCount()));
    }
}

// The EXR has been closed by OpenEXR; make it durable before it replaces the old file.
void SyncFile(const std::string &tmpPath) {
    int fd = ::open(tmpPath.c_str(), O_RDONLY);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}

int ChannelRank(const std::string &name) {
    static const char *const kColour[] = {"R", "G", "B", "A"};
    for (int i = 0; i < 4; ++i)
        if (name == kColour[i]) return i;
    return 4;
}

}  // namespace

void WriteExr(const std::string &path, const Image &image) {
    CheckImage(path, image);
    const std::string tmpPath = path + ".tmp." + std::to_string(::getpid());
    try {
        // The file must be closed (the OutputFile destroyed) before the rename.
        {
            Imf::Header header(image.width, image.height);
            header.compression() = Imf::ZIP_COMPRESSION;
            for (const auto &[name, value] : image.stringAttributes)
                header.insert(name, Imf::StringAttribute(value));
            Imf::FrameBuffer frameBuffer;
            for (size_t i = 0; i < image.channels.size(); ++i) {
                const std::string &name = image.channelNames[i];
                header.channels().insert(name, Imf::Channel(Imf::FLOAT));
                // OpenEXR's Slice takes char*, yet only reads through it when writing.
                char *base =
                    reinterpret_cast<char *>(const_cast<float *>(image.channels[i].data()));
                frameBuffer.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float),
                                                    sizeof(float) * size_t(image.width)));
            }
            Imf::OutputFile file(tmpPath.c_str(), header);
            file.setFrameBuffer(frameBuffer);
            file.writePixels(image.height);
        }
        SyncFile(tmpPath);
        if (std::rename(tmpPath.c_str(), path.c_str()) != 0)
            Fail(path, "rename failed: " + std::string(std::strerror(errno)));
    } catch (const FormatError &) {
        std::remove(tmpPath.c_str());
        throw;
    } catch (const std::exception &e) {
        std::remove(tmpPath.c_str());
        Fail(path, std::string("cannot write EXR: ") + e.what());
    }
}

Image ReadExr(const std::string &path) {
    // OpenEXR's message for a missing file repeats the path; say it plainly instead.
    if (std::FILE *probe = std::fopen(path.c_str(), "rb"))
        std::fclose(probe);
    else
        Fail(path, "cannot open: " + std::string(std::strerror(errno)));
    try {
        Imf::InputFile file(path.c_str());
        const Imf::Header &header = file.header();
        const Imath::Box2i dw = header.dataWindow();
        const int64_t width = int64_t(dw.max.x) - dw.min.x + 1;
        const int64_t height = int64_t(dw.max.y) - dw.min.y + 1;
        if (width <= 0 || height <= 0) Fail(path, "empty data window");

        std::vector<std::string> names;
        for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
            if (it.channel().xSampling != 1 || it.channel().ySampling != 1)
                Fail(path, std::string("subsampled channel ") + it.name() + " is not supported");
            names.push_back(it.name());
        }
        if (names.empty()) Fail(path, "no channels");
        if (uint64_t(width) * uint64_t(height) * names.size() > kMaxSamples)
            Fail(path, "image too large: " + std::to_string(width) + "x" + std::to_string(height) +
                           " with " + std::to_string(names.size()) + " channels");
        std::stable_sort(names.begin(), names.end(),
                         [](const std::string &a, const std::string &b) {
                             return ChannelRank(a) < ChannelRank(b);
                         });

        Image image{int(width), int(height)};
        Imf::FrameBuffer frameBuffer;
        for (const auto &name : names) {
            std::vector<float> &pixels = image.AddChannel(name);
            // Slice::Make offsets the base pointer by the data window origin without forming
            // an out-of-range pointer ourselves.
            frameBuffer.insert(name, Imf::Slice::Make(Imf::FLOAT, pixels.data(), dw));
        }
        file.setFrameBuffer(frameBuffer);
        file.readPixels(dw.min.y, dw.max.y);

        for (auto it = header.begin(); it != header.end(); ++it)
            if (const auto *s = dynamic_cast<const Imf::StringAttribute *>(&it.attribute()))
                image.stringAttributes.emplace_back(it.name(), s->value());
        return image;
    } catch (const FormatError &) {
        throw;
    } catch (const std::bad_alloc &) {
        Fail(path, "out of memory reading EXR");
    } catch (const std::exception &e) {
        // Iex::BaseExc derives from std::exception; its text already names the problem.
        Fail(path, std::string("cannot read EXR: ") + e.what());
    }
}

}  // namespace mg
