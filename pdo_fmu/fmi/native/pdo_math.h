/*
 * pdo_math.h: the math of the native FMUs, independent of the platform's libm, so that
 * every platform computes the same bits (docs/platforms.md).
 *
 * exp, expm1, sin and cos are pdo_exp ... pdo_cos of pdo_math.c (musl 1.2.5's libm, MIT;
 * third_party/README.md); sqrt, fabs and floor stay the C library's: IEEE 754 defines their
 * results exactly. Every file that includes this header is compiled without fused
 * multiply-add (a*b + c rounded once would change the bits on platforms with an FMA
 * instruction, aarch64 above all): pdo-fmu's build passes -ffp-contract=off, and the pragmas
 * below say the same to a rebuild from sources/ by a tool that does not (fmpy compile, CMake
 * with GNU C, MSVC).
 */
#ifndef PDO_MATH_H
#define PDO_MATH_H

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#endif

#include <math.h> /* sqrt, fabs, floor, isfinite */

#if defined(__GNUC__) && !defined(_WIN32)
#define PDO_MATH_API __attribute__((visibility("hidden"))) /* never exported by the FMU */
#else
#define PDO_MATH_API /* Windows: only the dllexport'ed FMI functions are exported */
#endif

PDO_MATH_API double pdo_exp(double x);
PDO_MATH_API double pdo_expm1(double x);
PDO_MATH_API double pdo_sin(double x);
PDO_MATH_API double pdo_cos(double x);

#endif
