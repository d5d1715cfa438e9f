#pragma once
// What the hand-vectorised kernels dispatch on, in one place (the layer file's Nearest, the
// renderer's footprint sums, the guide's table binning): MG_AVX2_TARGET when this compiler can
// build AVX2 functions (`target("avx2")`, no FMA) beside the baseline code, and CpuHasAvx2()
// when this CPU runs them. Each kernel gives the same bits as its scalar form.
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__) && !defined(__clang__)
#define MG_AVX2_TARGET 1
#endif

namespace mg {

inline bool CpuHasAvx2() {
#if defined(MG_AVX2_TARGET)
    static const bool has = [] {
        __builtin_cpu_init();
        return bool(__builtin_cpu_supports("avx2"));
    }();
    return has;
#else
    return false;
#endif
}

}  // namespace mg
