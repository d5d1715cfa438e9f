#include "formats/layer/layer_file.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <numeric>

#include "formats/common/atomic_file.h"
#include "formats/common/binary_io.h"
#include "formats/common/content_hash.h"
#include "formats/common/crc32c.h"
#include "formats/common/format_error.h"
#include "formats/layer/layer_file_detail.h"

namespace mg {
namespace {

// Bytes a sequential pass over a mapped layer reads before dropping their pages (open, Verify).
constexpr uint64_t kReleaseWindow = 4u << 20;

using namespace layer_detail;

// Layout constants (README.md, "Layout").
constexpr size_t kPreambleBytes = 16;
constexpr uint32_t kHeaderBytesV1 = 192;  // header section incl. its size field and CRC
constexpr size_t kHashFieldOffset = 64;   // contentHash within the header section
constexpr size_t kSectionEntryBytes = 32;
constexpr size_t kTrailerBytes = 16;
constexpr size_t kAlign = 64;
constexpr uint32_t kSectionEstimates = 1;
constexpr uint32_t kSectionCells = 2;
// Bits 0-15 of the flags word are required (a reader refuses unknown ones), 16-31 optional.
constexpr uint32_t kRequiredFlagsMask = 0xFFFF;
constexpr uint32_t kKnownFlags = 0;
constexpr uint32_t kTrailerMagic = 0x544C474D;  // "MGLT"

struct CellEntry {
    uint64_t key;
    uint32_t begin, count;
};
static_assert(sizeof(CellEntry) == 16, "cell table entry is 16 bytes");

uint64_t AlignUp(uint64_t v) { return (v + kAlign - 1) / kAlign * kAlign; }

bool KnownEstimateKind(uint32_t kind) {
    return kind == uint32_t(LayerEstimateKind::kPaper) || kind == uint32_t(LayerEstimateKind::kArea);
}

// Grid parameters, computed by the writer and stored in the header.
struct Grid {
    double origin[3] = {0, 0, 0};
    double cellSize = 1;
    uint32_t dims[3] = {1, 1, 1};
};

Grid ChooseGrid(const Bounds3 &b, bool empty, double cellSize) {
    Grid g;
    if (empty) {
        g.cellSize = cellSize;
        return g;
    }
    double extent = 0;
    for (int a = 0; a < 3; ++a) {
        g.origin[a] = b.lower[a];
        extent = std::max(extent, double(b.upper[a]) - double(b.lower[a]));
    }
    // Morton codes hold 21 bits per axis: coarsen the grid rather than overflow.
    g.cellSize = std::max(cellSize, extent / double(kMaxGridDim - 1) * (1 + 1e-9));
    double inv = 1 / g.cellSize;
    for (int a = 0; a < 3; ++a) {
        double n = std::floor((double(b.upper[a]) - g.origin[a]) * inv) + 1;
        g.dims[a] = uint32_t(std::clamp(n, 1.0, double(kMaxGridDim)));
    }
    return g;
}

void PutHeaderFields(ByteWriter &w, const LayerHeader &h, const Grid &g, uint64_t slots,
                     uint64_t occupied) {
    w.Write<uint32_t>(kHeaderBytesV1);
    w.Write(h.level);
    w.Write(h.radius);
    w.Write(h.sceneDiagonal);
    w.Write(h.count);
    for (int a = 0; a < 3; ++a) w.Write(h.bounds.lower[a]);
    for (int a = 0; a < 3; ++a) w.Write(h.bounds.upper[a]);
    w.Write(h.sceneHash);
    w.Write(h.parentHash);
    w.Write(h.contentHash);
    for (int a = 0; a < 3; ++a) w.Write(h.origin[a]);
    w.Write(h.radius0);
    w.Write(h.factor);
    w.Write(h.spacingFraction);
    w.Write(h.normalThreshold);
    w.Write(h.emittedPhotons);
    for (int a = 0; a < 3; ++a) w.Write(g.origin[a]);
    w.Write(g.cellSize);
    for (int a = 0; a < 3; ++a) w.Write(g.dims[a]);
    w.Write(uint32_t(h.estimate));
    w.Write(slots);
    w.Write(occupied);
    w.Write<uint32_t>(0);
}

uint64_t ContentHash(const std::vector<unsigned char> &headerSection, const void *estimates,
                     size_t estimateBytes, const void *cells, size_t cellBytes,
                     uint64_t window = ~uint64_t(0),
                     const std::function<void(const void *, uint64_t)> &afterWindow = {}) {
    // Over the estimates, the cells and every header field except the hash itself (and the
    // trailing CRC, which depends on the hash). Estimates and cells go in windows (the hasher
    // does not care where its input is split) so that Verify can drop the pages behind it.
    ContentHasher h;
    for (const auto &[data, size] : {std::pair<const void *, uint64_t>{estimates, estimateBytes},
                                     std::pair<const void *, uint64_t>{cells, cellBytes}}) {
        const auto *raw = static_cast<const unsigned char *>(data);
        for (uint64_t at = 0; at < size; at += window) {
            const uint64_t n = std::min<uint64_t>(size - at, window);
            h.Update(raw + at, n);
            if (afterWindow) afterWindow(raw + at, n);
        }
    }
    h.Update(headerSection.data(), kHashFieldOffset);
    h.Update(headerSection.data() + kHashFieldOffset + 8,
             kHeaderBytesV1 - 4 - kHashFieldOffset - 8);
    return h.Digest();
}

bool BytesLess(const LayerEstimate &a, const LayerEstimate &b) {
    return std::memcmp(&a, &b, sizeof a) < 0;
}

}  // namespace

const char *LayerEstimateKindName(LayerEstimateKind kind) {
    return kind == LayerEstimateKind::kPaper ? "paper" : "area";
}

bool ParseLayerEstimateKind(const std::string &name, LayerEstimateKind *out) {
    if (name == "paper") {
        *out = LayerEstimateKind::kPaper;
    } else if (name == "area") {
        *out = LayerEstimateKind::kArea;
    } else {
        return false;
    }
    return true;
}

// ---- writer ----

uint64_t WriteLayerFile(const std::string &path, LayerHeader header,
                        std::vector<LayerEstimate> estimates) {
    return layer_detail::WriteLayerFileWithGrid(path, header, std::move(estimates),
                                                kLayerCellSizeFactor, 0.5);
}

uint64_t layer_detail::WriteLayerFileWithGrid(const std::string &path, LayerHeader header,
                                              std::vector<LayerEstimate> estimates,
                                              float cellSizeFactor, double maxLoad) {
    auto fail = [&](const std::string &what) {
        throw FormatError(path, FormatError::kNoOffset, "cannot write layer: " + what);
    };
    if (!(header.radius > 0) || !std::isfinite(header.radius))
        fail("radius must be finite and > 0");
    if (estimates.size() > UINT32_MAX) fail("more than 2^32-1 estimates");
    if (!KnownEstimateKind(uint32_t(header.estimate))) fail("unknown estimate kind");
    header.count = estimates.size();
    header.bounds = Bounds3();
    for (size_t i = 0; i < estimates.size(); ++i) {
        if (!IsFinite(estimates[i].Position()))
            fail("estimate " + std::to_string(i) + " has a non-finite position");
        header.bounds.Extend(estimates[i].Position());
    }
    const Grid grid = ChooseGrid(header.bounds, estimates.empty(),
                                 double(cellSizeFactor) * double(header.radius));
    const double inv = 1 / grid.cellSize;

    // Sort by cell Morton code, ties by the estimate's bytes: the output depends only on the
    // set of estimates, not on their input order.
    std::vector<std::pair<uint64_t, uint32_t>> order(estimates.size());
    for (size_t i = 0; i < estimates.size(); ++i) {
        uint32_t c[3];
        for (int a = 0; a < 3; ++a)
            c[a] = uint32_t(
                CellCoord(estimates[i].position[a], grid.origin[a], inv, int64_t(grid.dims[a])));
        order[i] = {MortonCode3(c[0], c[1], c[2]), uint32_t(i)};
    }
    std::sort(order.begin(), order.end(), [&](const auto &a, const auto &b) {
        if (a.first != b.first) return a.first < b.first;
        return BytesLess(estimates[a.second], estimates[b.second]);
    });
    std::vector<LayerEstimate> sorted(estimates.size());
    for (size_t i = 0; i < order.size(); ++i) sorted[i] = estimates[order[i].second];
    estimates = std::vector<LayerEstimate>();

    // Cell table: open addressing, linear probing, load <= maxLoad (<= 0.5).
    uint64_t occupied = 0;
    for (size_t i = 0; i < order.size(); ++i)
        if (i == 0 || order[i].first != order[i - 1].first) ++occupied;
    maxLoad = std::clamp(maxLoad, 0.01, 0.5);
    uint64_t slots = 1;
    int shift = 64;
    while (double(occupied) > maxLoad * double(slots)) slots <<= 1, --shift;
    std::vector<CellEntry> cells(slots, CellEntry{0, 0, 0});
    for (size_t i = 0; i < order.size();) {
        size_t j = i;
        while (j < order.size() && order[j].first == order[i].first) ++j;
        uint64_t key = order[i].first + 1;
        uint64_t s = HashSlot(key, shift);
        while (cells[s].key != 0) s = (s + 1) & (slots - 1);
        cells[s] = {key, uint32_t(i), uint32_t(j - i)};
        i = j;
    }

    // Header (with contentHash 0, then the real hash), section table, trailer.
    const uint64_t estimatesOffset =
        AlignUp(kPreambleBytes + kHeaderBytesV1 + 8 + 2 * kSectionEntryBytes + 8);
    const uint64_t estimateBytes = sorted.size() * sizeof(LayerEstimate);
    const uint64_t cellsOffset = AlignUp(estimatesOffset + estimateBytes);
    const uint64_t cellBytes = cells.size() * sizeof(CellEntry);
    const uint64_t totalSize = cellsOffset + cellBytes + kTrailerBytes;

    header.contentHash = 0;
    ByteWriter hw;
    PutHeaderFields(hw, header, grid, slots, occupied);
    header.contentHash =
        ContentHash(hw.bytes(), sorted.data(), estimateBytes, cells.data(), cellBytes);
    std::memcpy(hw.bytes().data() + kHashFieldOffset, &header.contentHash, 8);

    ByteWriter w;
    w.WriteBytes(kLayerMagic, 8);
    w.Write(kLayerVersionMajor);
    w.Write(kLayerVersionMinor);
    w.Write<uint32_t>(kKnownFlags);
    w.WriteBytes(hw.bytes().data(), hw.size());
    const uint32_t headerCrc = Crc32c(w.bytes().data(), w.size());
    w.Write(headerCrc);
    const size_t tableStart = w.size();
    w.Write<uint32_t>(2);
    w.Write<uint32_t>(0);
    auto entry = [&](uint32_t kind, uint64_t offset, uint64_t length, uint32_t crc) {
        w.Write(kind);
        w.Write<uint32_t>(0);
        w.Write(offset);
        w.Write(length);
        w.Write(crc);
        w.Write<uint32_t>(0);
    };
    entry(kSectionEstimates, estimatesOffset, estimateBytes, Crc32c(sorted.data(), estimateBytes));
    entry(kSectionCells, cellsOffset, cellBytes, Crc32c(cells.data(), cellBytes));
    w.Write(Crc32c(w.bytes().data() + tableStart, w.size() - tableStart));
    w.Write<uint32_t>(0);
    w.PadTo(kAlign);

    ByteWriter trailer;
    trailer.Write(totalSize);
    trailer.Write(kTrailerMagic);
    trailer.Write(Crc32c(trailer.bytes().data(), trailer.size()));

    static const unsigned char kZeros[kAlign] = {};
    AtomicOutputFile out(path);
    out.Write(w.bytes().data(), w.size());
    out.Write(sorted.data(), estimateBytes);
    out.Write(kZeros, cellsOffset - (estimatesOffset + estimateBytes));
    out.Write(cells.data(), cellBytes);
    out.Write(trailer.bytes().data(), trailer.size());
    out.Commit();
    return header.contentHash;
}

// ---- reader ----

IrradianceLayer::IrradianceLayer(const std::string &path)
    : file_(std::make_unique<MappedFile>(path)) {
    static_assert(sizeof(Cell) == sizeof(CellEntry), "Cell mirrors the on-disk entry");
    const unsigned char *base = file_->data();
    const uint64_t size = file_->size();
    auto failAt = [&](uint64_t offset, const std::string &what) -> void {
        throw FormatError(path, offset, what);
    };
    if (size == 0) failAt(0, "empty file, not a layer file");
    ByteReader r(base, size, path);
    char magic[8];
    r.ReadBytes(magic, 8);
    if (std::memcmp(magic, kLayerMagic, 8) != 0) failAt(0, "not a layer file (bad magic)");
    const uint16_t major = r.Read<uint16_t>(), minor = r.Read<uint16_t>();
    if (major == kLayerVersionWithRadii)
        failAt(8, "layer file version " + std::to_string(major) + "." + std::to_string(minor) +
                      " is older than this reader (" + std::to_string(kLayerVersionMajor) + "." +
                      std::to_string(kLayerVersionMinor) +
                      "): its estimates carry disc radii, not areas; build the layers again with "
                      "this mg-layer");
    if (major != kLayerVersionMajor)
        failAt(8, "layer file version " + std::to_string(major) + "." + std::to_string(minor) +
                      (major > kLayerVersionMajor ? " is newer than" : " is not supported by") +
                      " this reader (" + std::to_string(kLayerVersionMajor) + "." +
                      std::to_string(kLayerVersionMinor) + ")");
    const uint32_t flags = r.Read<uint32_t>();
    if ((flags & kRequiredFlagsMask) & ~kKnownFlags)
        failAt(12,
               "unknown required flags 0x" + HashToHex(flags & kRequiredFlagsMask & ~kKnownFlags));

    // Header section.
    const uint32_t headerBytes = r.Read<uint32_t>();
    if (headerBytes < kHeaderBytesV1 || headerBytes % 4 != 0 || headerBytes > size - kPreambleBytes)
        failAt(16, "bad header size " + std::to_string(headerBytes));
    const uint64_t headerEnd = kPreambleBytes + headerBytes;
    uint32_t storedCrc;
    std::memcpy(&storedCrc, base + headerEnd - 4, 4);
    if (Crc32c(base, headerEnd - 4) != storedCrc) failAt(headerEnd - 4, "header checksum mismatch");
    LayerHeader &h = header_;
    h.level = r.Read<uint32_t>();
    h.radius = r.Read<float>();
    h.sceneDiagonal = r.Read<float>();
    h.count = r.Read<uint64_t>();
    for (int a = 0; a < 3; ++a) h.bounds.lower[a] = r.Read<float>();
    for (int a = 0; a < 3; ++a) h.bounds.upper[a] = r.Read<float>();
    h.sceneHash = r.Read<uint64_t>();
    h.parentHash = r.Read<uint64_t>();
    h.contentHash = r.Read<uint64_t>();
    for (int a = 0; a < 3; ++a) h.origin[a] = r.Read<double>();
    h.radius0 = r.Read<float>();
    h.factor = r.Read<float>();
    h.spacingFraction = r.Read<float>();
    h.normalThreshold = r.Read<float>();
    h.emittedPhotons = r.Read<uint64_t>();
    const uint64_t gridOffset = r.Offset();
    for (int a = 0; a < 3; ++a) gridOrigin_[a] = r.Read<double>();
    cellSize_ = r.Read<double>();
    for (int a = 0; a < 3; ++a) gridDims_[a] = r.Read<uint32_t>();
    const uint32_t estimateKind = r.Read<uint32_t>();
    const uint64_t slots = r.Read<uint64_t>();
    occupiedCells_ = r.Read<uint64_t>();

    // Field sanity: what the queries rely on, checked even when the CRC matches.
    if (!(h.radius > 0) || !std::isfinite(h.radius)) failAt(16 + 8, "radius not finite and > 0");
    if (h.count > UINT32_MAX) failAt(16 + 16, "estimate count above 2^32-1");
    if (!KnownEstimateKind(estimateKind))
        failAt(gridOffset + 44, "unknown estimate kind " + std::to_string(estimateKind));
    h.estimate = LayerEstimateKind(estimateKind);
    if (h.count > 0 &&
        !(IsFinite(h.bounds.lower) && IsFinite(h.bounds.upper) &&
          h.bounds.lower.x <= h.bounds.upper.x && h.bounds.lower.y <= h.bounds.upper.y &&
          h.bounds.lower.z <= h.bounds.upper.z))
        failAt(16 + 24, "bounds not finite");
    for (int a = 0; a < 3; ++a)
        if (!std::isfinite(gridOrigin_[a]) || gridDims_[a] < 1 || gridDims_[a] > kMaxGridDim)
            failAt(gridOffset, "bad grid origin or dimensions");
    // A denormal cell size would make 1 / cellSize infinite and every grid coordinate NaN.
    if (!(cellSize_ > 0) || !std::isfinite(cellSize_) || !std::isfinite(1 / cellSize_))
        failAt(gridOffset + 24, "bad cell size");
    invCellSize_ = 1 / cellSize_;
    if (slots == 0 || (slots & (slots - 1)) != 0 || slots > (uint64_t(1) << 40))
        failAt(gridOffset + 48, "cell slot count not a power of two");
    if (occupiedCells_ > slots / 2 || occupiedCells_ > h.count ||
        (h.count > 0 && occupiedCells_ == 0))
        failAt(gridOffset + 56, "bad occupied cell count");
    slotMask_ = slots - 1;
    hashShift_ = 64;
    for (uint64_t s = slots; s > 1; s >>= 1) --hashShift_;

    // Trailer: the total size catches truncation before any section is trusted.
    if (size < headerEnd + kTrailerBytes) failAt(size, "truncated: no room for the trailer");
    const uint64_t trailerOffset = size - kTrailerBytes;
    ByteReader t(base + trailerOffset, kTrailerBytes, path, trailerOffset);
    const uint64_t totalSize = t.Read<uint64_t>();
    const uint32_t trailerMagic = t.Read<uint32_t>(), trailerCrc = t.Read<uint32_t>();
    if (Crc32c(base + trailerOffset, 12) != trailerCrc || trailerMagic != kTrailerMagic)
        failAt(trailerOffset, "bad trailer (truncated or corrupt file)");
    if (totalSize != size)
        failAt(trailerOffset, "truncated or extended: trailer says " + std::to_string(totalSize) +
                                  " bytes, file has " + std::to_string(size));

    // Section table.
    r.Seek(headerEnd);
    const uint32_t sectionCount = r.Read<uint32_t>();
    r.Read<uint32_t>();
    if (sectionCount > (trailerOffset - headerEnd) / kSectionEntryBytes)
        failAt(headerEnd, "bad section count " + std::to_string(sectionCount));
    const uint64_t tableCrcOffset = headerEnd + 8 + uint64_t(sectionCount) * kSectionEntryBytes;
    if (tableCrcOffset + 8 > trailerOffset) failAt(headerEnd, "section table overruns the file");
    uint32_t tableCrc;
    std::memcpy(&tableCrc, base + tableCrcOffset, 4);
    if (Crc32c(base + headerEnd, tableCrcOffset - headerEnd) != tableCrc)
        failAt(tableCrcOffset, "section table checksum mismatch");
    const uint64_t dataStart = tableCrcOffset + 8;
    bool haveEstimates = false, haveCells = false;
    uint32_t cellsCrc = 0;
    uint64_t estimatesEnd = 0;
    for (uint32_t i = 0; i < sectionCount; ++i) {
        const uint64_t at = r.Offset();
        const uint32_t kind = r.Read<uint32_t>();
        r.Read<uint32_t>();
        const uint64_t offset = r.Read<uint64_t>(), length = r.Read<uint64_t>();
        const uint32_t crc = r.Read<uint32_t>();
        r.Read<uint32_t>();
        if (offset < dataStart || offset > trailerOffset || length > trailerOffset - offset)
            failAt(at, "section outside the file");
        if (kind == kSectionEstimates) {
            if (haveEstimates || offset % kAlign || length != h.count * sizeof(LayerEstimate))
                failAt(at, "bad estimates section (duplicate, misaligned, or length != count)");
            haveEstimates = true;
            estimatesOffset_ = offset;
            estimatesEnd = offset + length;
            estimatesCrc_ = crc;
        } else if (kind == kSectionCells) {
            if (haveCells || offset % kAlign || length != slots * sizeof(CellEntry))
                failAt(at, "bad cell section (duplicate, misaligned, or length != slots)");
            haveCells = true;
            cellsOffset_ = offset;
            cellsCrc = crc;
        }  // other kinds: added by a later minor version, skipped
    }
    if (!haveEstimates || !haveCells) failAt(headerEnd, "missing estimates or cell section");
    // The padding before the first section is covered by no checksum: it must be zero.
    for (uint64_t i = tableCrcOffset + 4; i < std::min(estimatesOffset_, cellsOffset_); ++i)
        if (base[i] != 0) failAt(i, "non-zero padding after the section table");
    if (cellsOffset_ < estimatesEnd && estimatesOffset_ < cellsOffset_ + slots * sizeof(CellEntry))
        failAt(headerEnd, "estimates and cell sections overlap");

    // Cell table: checksum, then every entry, so a query can never leave the estimates.
    // Both passes drop the table's pages behind them (kReleaseWindow): opening a layer larger
    // than a memory budget must not make it resident.
    const uint64_t cellBytes = slots * sizeof(CellEntry);
    uint32_t cellTableCrc = 0;
    for (uint64_t at = 0; at < cellBytes; at += kReleaseWindow) {
        const uint64_t n = std::min<uint64_t>(kReleaseWindow, cellBytes - at);
        cellTableCrc = Crc32c(base + cellsOffset_ + at, n, cellTableCrc);
        file_->Release(size_t(cellsOffset_ + at), size_t(n));
    }
    if (cellTableCrc != cellsCrc) failAt(cellsOffset_, "cell table checksum mismatch");
    cells_ = reinterpret_cast<const Cell *>(base + cellsOffset_);
    estimates_ = reinterpret_cast<const LayerEstimate *>(base + estimatesOffset_);
    uint64_t seen = 0, total = 0;
    // A lookup probes from the key's home slot to the first empty one: every key must sit in
    // that run (a key past an empty slot is never found). Keys whose run wraps past the last
    // slot are checked against the last empty slot at the end.
    int64_t lastEmpty = -1;
    uint64_t firstWrappedHome = slots, firstWrappedAt = 0;
    const uint64_t slotsPerWindow = kReleaseWindow / sizeof(CellEntry);
    for (uint64_t s = 0; s < slots; ++s) {
        if (s > 0 && s % slotsPerWindow == 0)
            file_->Release(size_t(cellsOffset_ + (s - slotsPerWindow) * sizeof(CellEntry)),
                           size_t(kReleaseWindow));
        const Cell &c = cells_[s];
        if (c.key == 0) {
            lastEmpty = int64_t(s);
            continue;
        }
        const uint64_t at = cellsOffset_ + s * sizeof(CellEntry);
        const uint64_t home = HashSlot(c.key, hashShift_);
        if (home <= s ? lastEmpty >= int64_t(home) : lastEmpty >= 0)
            failAt(at, "cell key not reachable from its hash slot");
        if (home > s && home < firstWrappedHome) firstWrappedHome = home, firstWrappedAt = at;
        const uint64_t m = c.key - 1;
        if ((m >> 63) != 0 || CompactBits3(m) >= gridDims_[0] ||
            CompactBits3(m >> 1) >= gridDims_[1] || CompactBits3(m >> 2) >= gridDims_[2])
            failAt(at, "cell key outside the grid");
        if (c.count == 0 || uint64_t(c.begin) + c.count > h.count)
            failAt(at, "cell range outside the estimates");
        ++seen;
        total += c.count;
    }
    file_->Release(size_t(cellsOffset_), size_t(cellBytes));
    if (lastEmpty >= int64_t(firstWrappedHome))
        failAt(firstWrappedAt, "cell key not reachable from its hash slot");
    if (seen != occupiedCells_ || total != h.count)
        failAt(cellsOffset_, "cell table does not cover the estimates exactly once");
    file_->AdviseRandom();
}

IrradianceLayer::~IrradianceLayer() = default;

const std::string &IrradianceLayer::path() const { return file_->path(); }

void IrradianceLayer::ReleasePages() const { file_->Release(0, file_->size()); }

void IrradianceLayer::Verify() const {
    // Each pass drops the pages it has read every kWindow bytes, so verifying a layer larger
    // than a memory budget keeps about two windows resident (the pages are clean and stay in
    // the page cache for the next pass).
    constexpr uint64_t kWindow = kReleaseWindow;
    const std::string &p = path();
    const unsigned char *base = file_->data();
    auto release = [&](const void *from, uint64_t n) {
        file_->Release(size_t(static_cast<const unsigned char *>(from) - base), size_t(n));
    };
    const uint64_t bytes = header_.count * sizeof(LayerEstimate);
    const auto *raw = reinterpret_cast<const unsigned char *>(estimates_);
    uint32_t crc = 0;
    for (uint64_t at = 0; at < bytes; at += kWindow) {
        const uint64_t n = std::min(kWindow, bytes - at);
        crc = Crc32c(raw + at, n, crc);
        release(raw + at, n);
    }
    if (crc != estimatesCrc_) throw FormatError(p, estimatesOffset_, "estimates checksum mismatch");
    // Beyond the checksum: every estimate lies in the cell whose range holds it, and the
    // content hash matches (a file rewritten with consistent CRCs but edited fields fails).
    // Random access would fault in whole large folios of the file, so both are read in file
    // order: the non-empty cells are copied out of the table (dropped window by window), sorted
    // by the start of their range, and the estimates walked with them.
    std::vector<Cell> cells;
    const uint64_t slotsPerWindow = kWindow / sizeof(Cell);
    for (uint64_t s = 0; s <= slotMask_; ++s) {
        if (cells_[s].key != 0) cells.push_back(cells_[s]);
        if ((s + 1) % slotsPerWindow == 0)
            release(&cells_[s + 1 - slotsPerWindow], slotsPerWindow * sizeof(Cell));
    }
    std::sort(cells.begin(), cells.end(),
              [](const Cell &a, const Cell &b) { return a.begin < b.begin; });
    uint64_t released = 0, next = 0, lastKey = 0;
    for (const Cell &c : cells) {
        // The writer's order: ranges back to back in increasing key order, so no two cells
        // share a key (a lookup finds one) and no estimate is left outside every cell.
        if (c.begin != next || c.key <= lastKey)
            throw FormatError(p, estimatesOffset_ + uint64_t(c.begin) * sizeof(LayerEstimate),
                              "cell ranges not in key order, back to back");
        next = uint64_t(c.begin) + c.count;
        lastKey = c.key;
        for (uint64_t i = c.begin; i < uint64_t(c.begin) + c.count; ++i) {
            const LayerEstimate &e = estimates_[i];
            const uint64_t at = estimatesOffset_ + i * sizeof(LayerEstimate);
            uint32_t xyz[3];
            for (int a = 0; a < 3; ++a) {
                // Unclamped (CellCoord clamps): an estimate beyond the grid would be filed in an
                // edge cell that the clipped query boxes near it never visit. The writer's grid
                // always covers the estimates.
                double g = std::floor((double(e.position[a]) - gridOrigin_[a]) * invCellSize_);
                if (!(g >= 0 && g < double(gridDims_[a])))
                    throw FormatError(p, at, "estimate outside the grid (or not finite)");
                xyz[a] = uint32_t(g);
            }
            if (MortonCode3(xyz[0], xyz[1], xyz[2]) + 1 != c.key)
                throw FormatError(p, at, "estimate outside its cell");
        }
        const uint64_t end = (uint64_t(c.begin) + c.count) * sizeof(LayerEstimate);
        if (end >= released + kWindow) {
            release(raw + released, end - released);
            released = end;
        }
    }
    std::vector<Cell>().swap(cells);
    release(raw, bytes);
    release(cells_, (slotMask_ + 1) * sizeof(Cell));
    for (uint64_t i = estimatesOffset_ + bytes; i < cellsOffset_; ++i)
        if (base[i] != 0) throw FormatError(p, i, "non-zero padding after the estimates");
    std::vector<unsigned char> headerSection(base + kPreambleBytes,
                                             base + kPreambleBytes + kHeaderBytesV1);
    if (ContentHash(headerSection, estimates_, bytes, cells_, (slotMask_ + 1) * sizeof(Cell),
                    kWindow, release) != header_.contentHash)
        throw FormatError(p, kPreambleBytes + kHashFieldOffset, "content hash mismatch");
}

}  // namespace mg
