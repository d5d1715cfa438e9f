#include "formats/image/image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <gtest/gtest.h>
#include <png.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "formats/common/format_error.h"
#include "tests/support/scratch_dir.h"

namespace mg {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, so parallel ctest runs never share files.
class ImageTest : public ::testing::Test {
   protected:
    void SetUp() override {
        const auto *info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::path(test::ScratchDir()) /
               ("mg_image_test_" + std::to_string(getpid()) + "_" + info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string Path(const std::string &name) const { return (dir_ / name).string(); }
    size_t FileCount() const {
        return size_t(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
    }
    fs::path dir_;
};

std::vector<char> ReadBytes(const std::string &path) {
    std::ifstream in(path, std::ios::binary);
    return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string &path, const char *data, size_t size) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(data, std::streamsize(size));
}

// Values that a lossy or half-float path would change: tiny, huge, negative, denormal, NaN.
Image MakeRenderLikeImage() {
    Image image(7, 5);
    const char *names[] = {"R",          "G",     "B",         "direct.R",
                           "indirect.R", "layer", "estimates", "fallbacks"};
    int c = 0;
    for (const char *name : names) {
        auto &pixels = image.AddChannel(name);
        for (size_t i = 0; i < pixels.size(); ++i)
            pixels[i] =
                float(std::sin(double(i * 31 + size_t(c) * 7))) * std::pow(10.0f, float(c) - 3);
        ++c;
    }
    (*image.FindChannel("R"))[0] = 1e-40f;  // denormal
    (*image.FindChannel("G"))[1] = -3.0e38f;
    (*image.FindChannel("B"))[2] = std::numeric_limits<float>::quiet_NaN();
    (*image.FindChannel("layer"))[3] = std::numeric_limits<float>::infinity();
    image.SetAttribute("mg.scene", "scenes/cornell.gltf");
    image.SetAttribute("mg.parameters", "{\"photons\": 1000000}");
    return image;
}

// Image ----------------------------------------------------------------------------------------

TEST(Image, AddAndFindChannels) {
    Image image(3, 2);
    image.AddChannel("R", 0.5f);
    EXPECT_EQ(image.FindChannel("R")->size(), 6u);
    EXPECT_EQ((*image.FindChannel("R"))[5], 0.5f);
    EXPECT_EQ(image.FindChannel("G"), nullptr);
    EXPECT_EQ(image.FindChannelIndex("R"), 0);
    EXPECT_THROW(image.AddChannel("R"), std::invalid_argument);
    EXPECT_THROW(image.AddChannel(""), std::invalid_argument);
    image.SetAttribute("a", "1");
    image.SetAttribute("a", "2");
    ASSERT_NE(image.FindAttribute("a"), nullptr);
    EXPECT_EQ(*image.FindAttribute("a"), "2");
    EXPECT_EQ(image.stringAttributes.size(), 1u);
}

// EXR ------------------------------------------------------------------------------------------

TEST_F(ImageTest, ExrRoundTripIsBitExact) {
    Image image = MakeRenderLikeImage();
    WriteExr(Path("a.exr"), image);
    EXPECT_EQ(FileCount(), 1u) << "temporary left behind";
    Image back = ReadExr(Path("a.exr"));
    ASSERT_EQ(back.width, 7);
    ASSERT_EQ(back.height, 5);
    ASSERT_EQ(back.channelNames.size(), image.channelNames.size());
    // Colour first, then the rest in EXR's (alphabetical) order.
    EXPECT_EQ(back.channelNames[0], "R");
    EXPECT_EQ(back.channelNames[1], "G");
    EXPECT_EQ(back.channelNames[2], "B");
    EXPECT_EQ(back.channelNames[3], "direct.R");
    for (size_t c = 0; c < image.channels.size(); ++c) {
        const auto *pixels = back.FindChannel(image.channelNames[c]);
        ASSERT_NE(pixels, nullptr) << image.channelNames[c];
        ASSERT_EQ(pixels->size(), image.channels[c].size());
        EXPECT_EQ(std::memcmp(pixels->data(), image.channels[c].data(), pixels->size() * 4), 0)
            << image.channelNames[c];
    }
    ASSERT_NE(back.FindAttribute("mg.scene"), nullptr);
    EXPECT_EQ(*back.FindAttribute("mg.scene"), "scenes/cornell.gltf");
    ASSERT_NE(back.FindAttribute("mg.parameters"), nullptr);
    EXPECT_EQ(*back.FindAttribute("mg.parameters"), "{\"photons\": 1000000}");
}

TEST_F(ImageTest, ExrOverwritesAtomically) {
    Image image(2, 2);
    image.AddChannel("Y", 1.0f);
    WriteExr(Path("a.exr"), image);
    image.channels[0][0] = 2.0f;
    WriteExr(Path("a.exr"), image);
    EXPECT_EQ(ReadExr(Path("a.exr")).channels[0][0], 2.0f);
    EXPECT_EQ(FileCount(), 1u);
}

TEST_F(ImageTest, ExrTruncatedAtEveryLengthIsFormatError) {
    Image image = MakeRenderLikeImage();
    WriteExr(Path("a.exr"), image);
    std::vector<char> bytes = ReadBytes(Path("a.exr"));
    ASSERT_GT(bytes.size(), 100u);
    for (size_t n = 0; n < bytes.size(); ++n) {
        WriteBytes(Path("t.exr"), bytes.data(), n);
        try {
            ReadExr(Path("t.exr"));
            ADD_FAILURE() << "truncated to " << n << " bytes was accepted";
        } catch (const FormatError &e) {
            EXPECT_EQ(e.path(), Path("t.exr"));
            EXPECT_EQ(e.offset(), FormatError::kNoOffset);
        }
    }
}

TEST_F(ImageTest, ExrBitFlipsNeverCrash) {
    Image image = MakeRenderLikeImage();
    WriteExr(Path("a.exr"), image);
    std::vector<char> bytes = ReadBytes(Path("a.exr"));
    // A flip may land in pixel data and still decode; what matters is no crash and no
    // exception other than FormatError.
    for (size_t i = 0; i < bytes.size(); ++i) {
        std::vector<char> flipped = bytes;
        flipped[i] = char(flipped[i] ^ (1 << (i % 8)));
        WriteBytes(Path("f.exr"), flipped.data(), flipped.size());
        try {
            ReadExr(Path("f.exr"));
        } catch (const FormatError &) {
        }
    }
}

TEST_F(ImageTest, ExrRejectsMissingAndNonExrFiles) {
    EXPECT_THROW(ReadExr(Path("missing.exr")), FormatError);
    const char text[] = "P6 not an exr at all";
    WriteBytes(Path("x.exr"), text, sizeof text);
    EXPECT_THROW(ReadExr(Path("x.exr")), FormatError);
}

TEST_F(ImageTest, ExrWriteErrorsLeaveNoFile) {
    Image image(2, 2);
    image.AddChannel("R");
    EXPECT_THROW(WriteExr(Path("no/such/dir/a.exr"), image), FormatError);
    image.SetAttribute("compression", "none");  // reserved by OpenEXR with another type
    EXPECT_THROW(WriteExr(Path("b.exr"), image), FormatError);
    Image bad(2, 2);
    bad.channelNames.push_back("R");
    bad.channels.emplace_back(3, 0.0f);  // wrong size
    EXPECT_THROW(WriteExr(Path("c.exr"), bad), FormatError);
    EXPECT_EQ(FileCount(), 0u);
}

TEST_F(ImageTest, ExrReadsOffsetDataWindow) {
    // Files from other tools may have a data window that does not start at (0,0).
    Imf::Header header(Imath::Box2i({0, 0}, {9, 9}), Imath::Box2i({3, 4}, {5, 5}));
    header.channels().insert("R", Imf::Channel(Imf::FLOAT));
    std::vector<float> pixels = {1, 2, 3, 4, 5, 6};
    Imf::FrameBuffer fb;
    fb.insert("R", Imf::Slice::Make(Imf::FLOAT, pixels.data(), header.dataWindow()));
    {
        Imf::OutputFile out(Path("w.exr").c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(2);
    }
    Image image = ReadExr(Path("w.exr"));
    ASSERT_EQ(image.width, 3);
    ASSERT_EQ(image.height, 2);
    EXPECT_EQ(*image.FindChannel("R"), pixels);
}

TEST_F(ImageTest, ExrReadsHalfChannelsAsFloat) {
    Imf::Header header(2, 1);
    header.channels().insert("Y", Imf::Channel(Imf::HALF));
    std::vector<half> pixels = {half(0.5f), half(-2.0f)};
    Imf::FrameBuffer fb;
    fb.insert("Y", Imf::Slice::Make(Imf::HALF, pixels.data(), header.dataWindow()));
    {
        Imf::OutputFile out(Path("h.exr").c_str(), header);
        out.setFrameBuffer(fb);
        out.writePixels(1);
    }
    EXPECT_EQ(*ReadExr(Path("h.exr")).FindChannel("Y"), (std::vector<float>{0.5f, -2.0f}));
}

// PNG and tone mapping ------------------------------------------------------------------------

TEST(Srgb, KnownValues) {
    EXPECT_EQ(LinearToSrgb8(0.0f), 0);
    EXPECT_EQ(LinearToSrgb8(1.0f), 255);
    EXPECT_EQ(LinearToSrgb8(0.5f), 188);
    EXPECT_EQ(LinearToSrgb8(0.18f), 118);  // middle grey
    EXPECT_EQ(LinearToSrgb8(-1.0f), 0);
    EXPECT_EQ(LinearToSrgb8(7.0f), 255);
    EXPECT_EQ(LinearToSrgb8(std::numeric_limits<float>::quiet_NaN()), 0);
    EXPECT_EQ(LinearToSrgb8(std::numeric_limits<float>::infinity()), 255);
    EXPECT_FLOAT_EQ(SrgbOetf(0.001f), 0.01292f);  // the linear segment
}

TEST(ToneMap, ExposureThenClamp) {
    Image image(2, 1);
    image.AddChannel("R", 0.25f);
    image.AddChannel("G", 1.0f);
    image.AddChannel("B", 0.0f);
    std::vector<uint8_t> rgb = ToneMapSrgb(image, 2.0f);
    EXPECT_EQ(rgb, (std::vector<uint8_t>{188, 255, 0, 188, 255, 0}));
    image.channelNames[2] = "Z";
    EXPECT_THROW(ToneMapSrgb(image), std::invalid_argument);
}

TEST(ToneMap, AutoExposureIgnoresFireflies) {
    Image image(101, 1);
    image.AddChannel("R", 0.5f);
    image.AddChannel("G", 0.5f);
    image.AddChannel("B", 0.5f);
    for (auto &c : image.channels) c[42] = 1000.0f;
    EXPECT_FLOAT_EQ(AutoExposure(image), 2.0f);
    for (auto &c : image.channels) std::fill(c.begin(), c.end(), 0.0f);
    EXPECT_EQ(AutoExposure(image), 1.0f);
}

TEST_F(ImageTest, PngIsReadableByLibpng) {
    const int w = 3, h = 2;
    std::vector<uint8_t> rgb(w * h * 3, 0);
    // Pixel (x=2, y=1): bottom right.
    rgb[(1 * w + 2) * 3 + 0] = 10;
    rgb[(1 * w + 2) * 3 + 1] = 200;
    rgb[(1 * w + 2) * 3 + 2] = 255;
    WritePng(Path("a.png"), w, h, rgb);
    EXPECT_EQ(FileCount(), 1u);

    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    ASSERT_TRUE(png_image_begin_read_from_file(&image, Path("a.png").c_str())) << image.message;
    EXPECT_EQ(image.width, 3u);
    EXPECT_EQ(image.height, 2u);
    image.format = PNG_FORMAT_RGB;
    std::vector<uint8_t> back(PNG_IMAGE_SIZE(image));
    ASSERT_TRUE(png_image_finish_read(&image, nullptr, back.data(), 0, nullptr)) << image.message;
    EXPECT_EQ(back, rgb);

    EXPECT_THROW(WritePng(Path("b.png"), w, h, std::vector<uint8_t>(5)), FormatError);
    EXPECT_THROW(WritePng(Path("no/dir/c.png"), w, h, rgb), FormatError);
    EXPECT_EQ(FileCount(), 1u);
}

}  // namespace
}  // namespace mg
