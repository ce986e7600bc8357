/*
 * The PDO quantiser, written once: b = sgn(y) with sgn(0) = +1 (eq. (10),
 * docs/design.md §1; -0.0 counts as 0), as pdo_fmu.core.controller.quantise.
 * Used by pulse_controller.c for the bit output b and for the bit sampled
 * into the delay line.
 */
#ifndef PDO_QUANTISE_H
#define PDO_QUANTISE_H

static inline int quantise(double y) { return y >= 0.0 ? 1 : -1; }

#endif
