#pragma once
/// \file
/// \brief Reader of QPS files (MPS with a quadratic objective section), the format of the
/// Maros-Meszaros convex QP test set.
///
/// The file describes
///
///     minimise    1/2 x'Qx + c'x + c0
///     subject to  rows (E: a'x = b, L: a'x <= b, G: a'x >= b, possibly ranged),
///                 bounds on x (default [0, +inf)),
///
/// and is returned in locoman's form (problem.hpp): P = Q (upper triangle), q = c, c = c0,
/// l <= Ax <= u from the E/L/G rows in file order, and the box xl <= x <= xu (always present: MPS
/// variables have default bounds).
///
/// Sections, in this order (RHS, RANGES, BOUNDS and the quadratic section may come in any order
/// after COLUMNS, each at most once): NAME, ROWS, COLUMNS, RHS, RANGES, BOUNDS,
/// QUADOBJ / QSECTION / QMATRIX, ENDATA. Lines whose first character is '*' and blank lines are
/// ignored; a line whose first character is not blank is a section header.
///
/// Format rules:
/// - Fixed or free format is detected per file: the file is read by whitespace-separated tokens,
///   unless some data line does not fit the free format (wrong number of fields, a non-numeric
///   value) while every data line fits the fixed MPS columns (fields at columns 2-3, 5-12, 15-22,
///   25-36, 40-47, 50-61); then every line is read by columns, which allows names containing
///   spaces (QFORPLAN).
/// - ROWS: types N, E, L, G. The first N row is the objective; further N rows are free rows and
///   are dropped (their COLUMNS, RHS and RANGES entries are ignored).
/// - COLUMNS: each column's entries are contiguous. A (row, column) entry given twice is an
///   error. Integer MARKER lines are an error.
/// - RHS: the RHS entry of the objective row is MINUS the objective constant (c = -rhs). Only the
///   first RHS set (by name) is used; the same holds for RANGES and BOUNDS.
/// - RANGES R on row i with right-hand side b: E rows give [b, b+|R|] for R > 0 and [b-|R|, b]
///   for R < 0 (R = 0 keeps the equality), L rows [b-|R|, b], G rows [b, b+|R|].
/// - BOUNDS: LO, UP, FX, FR, MI, PL. An UP bound < 0 on a variable that has no LO/MI/FX/FR lower
///   bound makes the lower bound -inf (the classic MPS rule); otherwise the lower bound stays (0
///   by default). Integer bound types (BV, LI, UI) and semi-continuous bounds (SC) are errors.
/// - QUADOBJ and QSECTION hold one triangle of the symmetric Q (normally the lower one; an entry
///   may name (i, j) or (j, i), not both). QMATRIX holds the full matrix: P_ij = (Q_ij + Q_ji)/2.
/// - Numbers are decimal (a Fortran 'D' exponent is accepted); NaN, infinities and overflowing
///   values are errors. Values such as 1e30 are taken literally (no implicit infinity).
/// - Entries with value 0 are dropped from P and A (they do not count as nonzeros).
///
/// Malformed input (missing file, unknown section or row type, a number that does not parse, an
/// unknown row or column name, a data line outside its section, duplicated names or entries, no N
/// row, a missing ENDATA) throws locoman::ParseError with the file, the 1-based line and a message
/// saying what was expected and what was found.

#include <string>

#include "locoman/qp/problem.hpp"

namespace locoman::qp {

/// \brief Reads the QPS file at `path` (see the file comment for the rules).
///
/// Returns a Problem whose `name` is the NAME line's name; P (n x n, upper triangle) and A (m x n)
/// are CSC and compressed; l, u have size m; xl, xu have size n. Throws locoman::ParseError for
/// unreadable or malformed input. Reading a 2 MB file (LISWET1, 10002 variables) takes
/// about 15 ms (Release build).
[[nodiscard]] Problem readQps(const std::string& path);

/// \brief Parses a QPS/SIF text held in memory (readQps after its size check and read; the fuzz target's entry
/// point). `path` names the source in the errors.
[[nodiscard]] Problem parseQps(std::string text, const std::string& path);

}  // namespace locoman::qp
