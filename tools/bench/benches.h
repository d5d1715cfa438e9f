#pragma once
// The mg-bench subcommands. Each takes its own argv (argv[0] = the subcommand's name), prints
// its tables to stdout and writes CSV (and plots) under --out.
namespace mg::bench {

int EmitBench(int argc, char **argv);     // photons/s and rays/s against raw Embree
int LayersBench(int argc, char **argv);   // the layer chain: time, memory, sizes, queries
int RenderBench(int argc, char **argv);   // gather modes against rays-only; the paper's table
int SweepBench(int argc, char **argv);    // speed against error
int PaperBench(int argc, char **argv);    // the paper's section 5 table, with error columns
int CornellBench(int argc, char **argv);  // against an external (Tungsten) reference
int BiasBench(int argc, char **argv);     // every mode's bias per scene against path references
int EqualTimeBench(int argc, char **argv);  // the pipeline against path tracing at equal CPU time
int MapBench(int argc, char **argv);  // the map at the camera's hits against path-traced irradiance
int CyclesBench(int argc, char **argv);  // mg-run's defaults against Blender's Cycles at equal time

}  // namespace mg::bench
