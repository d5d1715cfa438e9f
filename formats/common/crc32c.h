#pragma once
// CRC32C (Castagnoli), the checksum of every section of every on-disk format.
#include <cstddef>
#include <cstdint>

namespace mg {

// Continues `crc` (0 to start) over `size` bytes.
uint32_t Crc32c(const void *data, size_t size, uint32_t crc = 0);

}  // namespace mg
