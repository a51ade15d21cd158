#pragma once
// Strict parsing of the plain-text tables users give us (kernel CSV files, particle CSV files, LIGGGHTS
// dumps): a cell is a number only if all of it is ("1.23xyz" is not 1.23), and messages cite the file and
// the 1-based line.
#include <string>
#include <string_view>
#include <vector>

namespace granulate::text {

/// s without leading and trailing blanks (space, tab, CR).
std::string_view trim(std::string_view s);
/// True (and v set) when the whole of s, blanks around it aside, is a finite decimal number; a leading '+'
/// is allowed.
bool parse_number(std::string_view s, double& v);
/// True (and v set) when the whole of s is a decimal integer.
bool parse_integer(std::string_view s, long long& v);
/// Splits at `delim` (cells trimmed); with delim == ' ' splits at runs of blanks instead.
std::vector<std::string> split(std::string_view s, char delim);
/// True for a line that holds nothing (blank) or only a comment starting with '#', indented or not.
bool is_blank_or_comment(std::string_view s);

}  // namespace granulate::text
