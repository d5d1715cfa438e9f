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

#include "formats/common/atomic_file.h"
#include "formats/common/format_error.h"
#include "formats/common/mapped_file.h"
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

// OpenEXR streams over memory: the encoded file is assembled in memory (OpenEXR seeks back to
// write its offset table) and then goes out through AtomicOutputFile, which knows stdout,
// devices, FIFOs and the temporary-and-rename of regular files; reading goes through
// MappedFile, which maps a regular file and reads stdin or a pipe.
class MemoryOStream : public Imf::OStream {
  public:
    explicit MemoryOStream(const std::string &path) : Imf::OStream(path.c_str()) {}
    void write(const char c[], int n) override {
        if (pos_ + size_t(n) > bytes_.size()) bytes_.resize(pos_ + size_t(n));
        std::memcpy(bytes_.data() + pos_, c, size_t(n));
        pos_ += size_t(n);
    }
    uint64_t tellp() override { return pos_; }
    void seekp(uint64_t pos) override { pos_ = size_t(pos); }
    const std::vector<char> &bytes() const { return bytes_; }

  private:
    std::vector<char> bytes_;
    size_t pos_ = 0;
};

class MemoryIStream : public Imf::IStream {
  public:
    explicit MemoryIStream(const MappedFile &file)
        : Imf::IStream(file.path().c_str()),
          data_(reinterpret_cast<const char *>(file.data())),
          size_(file.size()) {}
    bool isMemoryMapped() const override { return true; }
    bool read(char c[], int n) override {
        std::memcpy(c, Take(n), size_t(n));
        return pos_ < size_;
    }
    char *readMemoryMapped(int n) override { return const_cast<char *>(Take(n)); }
    uint64_t tellg() override { return pos_; }
    void seekg(uint64_t pos) override { pos_ = size_t(pos); }

  private:
    const char *Take(int n) {
        if (n < 0 || pos_ > size_ || size_t(n) > size_ - pos_)
            throw Iex::InputExc("unexpected end of file at offset " + std::to_string(pos_));
        const char *p = data_ + pos_;
        pos_ += size_t(n);
        return p;
    }
    const char *data_;
    size_t size_, pos_ = 0;
};

int ChannelRank(const std::string &name) {
    static const char *const kColour[] = {"R", "G", "B", "A"};
    for (int i = 0; i < 4; ++i)
        if (name == kColour[i]) return i;
    return 4;
}

}  // namespace

void WriteExr(const std::string &path, const Image &image) {
    CheckImage(path, image);
    MemoryOStream encoded(path);
    try {
        Imf::Header header(image.width, image.height);
        header.compression() = Imf::ZIP_COMPRESSION;
        for (const auto &[name, value] : image.stringAttributes)
            header.insert(name, Imf::StringAttribute(value));
        Imf::FrameBuffer frameBuffer;
        for (size_t i = 0; i < image.channels.size(); ++i) {
            const std::string &name = image.channelNames[i];
            header.channels().insert(name, Imf::Channel(Imf::FLOAT));
            // OpenEXR's Slice takes char*, yet only reads through it when writing.
            char *base = reinterpret_cast<char *>(const_cast<float *>(image.channels[i].data()));
            frameBuffer.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float),
                                                sizeof(float) * size_t(image.width)));
        }
        // The OutputFile completes the offset table when it is destroyed.
        Imf::OutputFile file(encoded, header);
        file.setFrameBuffer(frameBuffer);
        file.writePixels(image.height);
    } catch (const FormatError &) {
        throw;
    } catch (const std::exception &e) {
        Fail(path, std::string("cannot write EXR: ") + e.what());
    }
    AtomicOutputFile out(path);
    out.Write(encoded.bytes().data(), encoded.bytes().size());
    out.Commit();
}

Image ReadExr(const std::string &path) {
    const MappedFile mapped(path);  // "-" and pipes are read into memory
    try {
        MemoryIStream stream(mapped);
        Imf::InputFile file(stream);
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
