#pragma once
// mg-run's record of finished steps, OUTDIR/steps.json, so that a run after an interruption (or
// with some options changed) redoes only what is missing or stale.
//
// A step (mg-emit, mg-layer K, mg-render) is reused when steps.json holds it with
//   - the same options: the stage's command line without what does not change its bytes
//     (--threads, --memory, --quiet) and with the paths inside OUTDIR relative to it;
//   - the same inputs: the scene's content hash, the content hash of the parent file now
//     there (the photon file or layer K-1; a layer's header carries it too) and the hash of
//     the stage's executable (another build may write other bytes);
//   - every output there and verified: photon and layer files through all their checksums and
//     their content hash, images and --stats files by the hash of their bytes, all equal to
//     what was recorded when the step finished.
// Hashes, not times, decide: a step redone with the same inputs gives the same bytes (every
// stage is deterministic), so the steps after it are still reused.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace mg {

struct StepRecord {
    std::string name;                                        // "mg-emit", "mg-layer 0", ...
    std::vector<std::string> options;                        // RecordedOptions()
    std::vector<std::pair<std::string, uint64_t>> inputs;    // ("scene" or a file name, hash)
    std::vector<std::pair<std::string, uint64_t>> outputs;   // (file name in OUTDIR, hash)
};

class StepLog {
  public:
    // Reads path when it exists (ignored with forget: --force); a damaged file counts as empty.
    StepLog(std::string path, bool forget);
    bool empty() const { return steps_.empty(); }
    // The record of step `name` if its options and inputs equal want's, else nullptr; *why says
    // what differs (empty when nothing was recorded).
    const StepRecord *Match(const StepRecord &want, std::string *why) const;
    // Adds or replaces the record of want.name and rewrites the file (atomically).
    void Record(const StepRecord &step);

  private:
    std::string path_;
    std::vector<StepRecord> steps_;
};

// The stage's options as recorded: argv without argv[0], --threads/--memory and their values and
// --quiet; paths inside outDir relative to it, the scene as "SCENE".
std::vector<std::string> RecordedOptions(const std::vector<std::string> &argv,
                                         const std::string &outDir, const std::string &scene);

// The content hash of a file, told apart by its magic: photon files and layers their own
// (verify: after reading and checking every checksum), anything else the hash of its bytes.
// Throws FormatError when it is missing or does not verify.
uint64_t FileContentHash(const std::string &path, bool verify);

// Checks that every output of a record is in dir and verifies with the recorded hash; returns
// "" or what is wrong. Outputs named in mayBeMissing may be absent.
std::string CheckOutputs(const StepRecord &record, const std::string &dir,
                         const std::vector<std::string> &mayBeMissing = {});

}  // namespace mg
