#pragma once
// Re-export: the definitions live in formats/common/morton.h, at the bottom of the layering
// (formats include nothing under stages/; stages use them through here or directly).
#include "formats/common/morton.h"
