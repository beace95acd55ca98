// Petoi's gaits for the Bittle, copied unchanged from the OpenCat firmware: PetoiCamp/OpenCat, src/InstinctBittle.h
// (commit 54da7b7, June 2025). Each gait is {period, expected roll, expected pitch, angleRatio, frames...}; a frame
// is 8 angles in degrees (x angleRatio): shoulders 8 LF, 9 RF, 10 RB, 11 LB, then knees 12 LF, 13 RF, 14 RB, 15 LB.
// Read by sweep/trial/controllers/skill.py (controller=skill controller.skill=<name>).
//
// MIT License
//
// Copyright (c) 2022 Rongzhong Li
//
// Permission is hereby granted, free of charge, to any person obtaining a copy
// of this software and associated documentation files (the "Software"), to deal
// in the Software without restriction, including without limitation the rights
// to use, copy, modify, merge, publish, distribute, sublicense, and/or sell
// copies of the Software, and to permit persons to whom the Software is
// furnished to do so, subject to the following conditions:
//
// The above copyright notice and this permission notice shall be included in all
// copies or substantial portions of the Software.
//
// THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND, EXPRESS OR
// IMPLIED, INCLUDING BUT NOT LIMITED TO THE WARRANTIES OF MERCHANTABILITY,
// FITNESS FOR A PARTICULAR PURPOSE AND NONINFRINGEMENT. IN NO EVENT SHALL THE
// AUTHORS OR COPYRIGHT HOLDERS BE LIABLE FOR ANY CLAIM, DAMAGES OR OTHER
// LIABILITY, WHETHER IN AN ACTION OF CONTRACT, TORT OR OTHERWISE, ARISING FROM,
// OUT OF OR IN CONNECTION WITH THE SOFTWARE OR THE USE OR OTHER DEALINGS IN THE
// SOFTWARE.

const int8_t crF[] PROGMEM = { 
34, 0, 2, 1,
  42,  73,  83,  75, -43, -42, -49, -41,
  37,  75,  78,  77, -41, -41, -50, -41,
  36,  78,  73,  80, -38, -41, -50, -41,
  37,  81,  68,  82, -36, -41, -50, -40,
  41,  83,  62,  85, -36, -40, -48, -40,
  42,  88,  57,  85, -36, -40, -47, -39,
  45,  92,  51,  88, -37, -44, -44, -38,
  48,  91,  50,  90, -38, -45, -41, -37,
  51,  89,  55,  91, -39, -48, -40, -36,
  53,  84,  55,  93, -40, -49, -40, -35,
  56,  80,  58,  99, -40, -50, -41, -37,
  59,  75,  61, 101, -41, -50, -41, -40,
  62,  69,  64, 101, -41, -50, -41, -42,
  64,  64,  65,  99, -41, -49, -41, -44,
  67,  58,  68,  95, -42, -48, -42, -46,
  70,  53,  71,  92, -42, -47, -42, -47,
  73,  48,  74,  88, -42, -45, -41, -48,
  74,  42,  75,  83, -41, -43, -41, -49,
  77,  37,  78,  78, -41, -41, -41, -50,
  80,  36,  81,  73, -41, -38, -41, -50,
  82,  37,  83,  68, -40, -36, -40, -50,
  85,  41,  85,  62, -40, -36, -40, -48,
  89,  42,  87,  57, -41, -36, -39, -47,
  93,  45,  89,  51, -45, -37, -38, -44,
  92,  48,  91,  50, -47, -38, -37, -41,
  88,  51,  93,  55, -48, -39, -36, -40,
  83,  53,  96,  55, -49, -40, -35, -40,
  78,  56, 100,  58, -50, -40, -38, -41,
  73,  59, 102,  61, -50, -41, -42, -41,
  68,  62,  99,  64, -50, -41, -43, -41,
  62,  64,  96,  65, -48, -41, -45, -41,
  57,  67,  93,  68, -47, -42, -47, -42,
  51,  70,  89,  71, -46, -42, -48, -42,
  46,  73,  84,  74, -45, -42, -49, -41,
};
const int8_t trF[] PROGMEM = { 
21, 0, 0, 1,
  41,  47,  52,  59,   9,   0,  11,   3,
  46,  35,  55,  49,  11,   2,  16,   0,
  51,  21,  57,  38,  13,   9,  22,   1,
  54,  11,  58,  30,  16,  16,  29,   3,
  57,   9,  58,  26,  21,  20,  39,   8,
  57,   9,  54,  26,  28,  22,  51,  11,
  58,  11,  56,  28,  28,  22,  51,  12,
  62,  17,  61,  34,  22,  18,  43,  10,
  65,  25,  64,  40,  16,  13,  36,   9,
  60,  32,  65,  46,   7,  10,  18,   9,
  52,  39,  61,  51,   2,   9,   8,  10,
  42,  44,  55,  54,   0,  11,   1,  16,
  28,  49,  44,  57,   5,  12,   0,  20,
  13,  53,  31,  58,  14,  15,   3,  27,
   9,  56,  27,  58,  18,  19,   7,  35,
   8,  57,  26,  55,  22,  27,  10,  49,
   9,  58,  27,  56,  24,  27,  12,  49,
  12,  61,  30,  59,  21,  24,  11,  45,
  21,  64,  37,  63,  15,  19,   9,  39,
  28,  62,  43,  65,  12,  10,   9,  24,
  36,  55,  49,  63,   9,   3,  10,  12,
};
const int8_t wkF[] PROGMEM = { 
39, 0, 0, 1,
  18,  54,  58,  52,   7,  13,  -2,   9,
  14,  56,  52,  54,  12,  14,  -3,  10,
  15,  57,  46,  55,  17,  15,  -4,  11,
  16,  58,  38,  57,  16,  17,  -2,  12,
  19,  59,  31,  58,  13,  19,   1,  14,
  22,  59,  24,  60,  12,  22,   6,  14,
  26,  60,  21,  61,  10,  24,  12,  16,
  28,  58,  23,  62,   9,  30,  16,  18,
  31,  61,  25,  63,   8,  30,  13,  20,
  34,  67,  28,  63,   7,  23,  12,  24,
  36,  69,  31,  63,   6,  15,  11,  27,
  38,  68,  34,  63,   7,   8,  10,  31,
  41,  65,  36,  62,   7,   3,   9,  35,
  43,  60,  39,  65,   7,  -1,   9,  37,
  46,  55,  41,  70,   7,  -3,   9,  27,
  47,  50,  43,  71,   7,  -5,   9,  23,
  49,  43,  47,  71,   8,  -5,   7,  14,
  51,  35,  48,  69,   8,  -3,   8,   8,
  53,  28,  51,  66,   9,   1,   8,   2,
  54,  18,  52,  63,  12,   7,   9,  -2,
  55,  15,  54,  56,  14,  10,  10,  -3,
  56,  13,  55,  51,  15,  16,  11,  -4,
  57,  16,  57,  43,  17,  16,  12,  -3,
  58,  18,  58,  36,  19,  14,  14,  -2,
  59,  21,  60,  28,  21,  12,  14,   2,
  60,  25,  61,  23,  24,  10,  16,   9,
  60,  28,  62,  22,  27,   9,  18,  15,
  60,  31,  63,  23,  30,   8,  20,  16,
  66,  32,  63,  26,  24,   7,  24,  13,
  68,  35,  63,  29,  19,   6,  27,  11,
  68,  38,  63,  32,  10,   6,  31,  10,
  66,  40,  62,  35,   4,   7,  35,  10,
  62,  42,  65,  37,   0,   7,  37,   9,
  57,  45,  70,  39,  -2,   7,  27,   9,
  52,  47,  71,  41,  -5,   7,  23,   9,
  45,  48,  71,  44,  -5,   8,  14,   9,
  38,  51,  69,  47,  -3,   8,   8,   7,
  30,  52,  66,  49,  -1,   9,   2,   8,
  22,  53,  63,  51,   4,  12,  -2,   8,
};
