#pragma once
// Re-export: the definitions live in formats/common/math.h, at the bottom of the layering
// (formats include nothing under stages/; stages use them through here or directly).
#include "formats/common/math.h"
