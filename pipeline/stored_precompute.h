#pragma once
/// The stored precompute of a chunked animate: GuidedDeformation's harmonic basis H (#V x K,
/// deform/guided_deformation.h), the part of its Precompute that depends only on the scan and
/// its marker vertices, written once per take and read by every animate chunk instead of
/// factoring and solving the harmonic system again (GuidedDeformation::Options::
/// given_harmonic_basis). The position system's factor (LᵀL + AᵀA) is not stored: it is
/// CHOLMOD's supernodal factor inside deform/sparse_cholesky.cc, which has no serialization;
/// each chunk factors it again.
///
/// File format (binary, little-endian as written by x86-64 and arm64):
///
///     char[8]      "MVCAPHB\0"                  magic
///     uint32       format version (kStoredPrecomputeVersion)
///     uint32       0                            reserved
///     char[64]     inputs key (HarmonicBasisKey), lowercase hex SHA-256
///     int64        rows (#V), int64 columns (K)
///     double[#V K] the basis, column-major
///     char[64]     SHA-256 (hex) of every byte before it
///
/// A file of another format or version, one whose last hash does not match (truncated or
/// corrupted) or one made for other inputs (stale) is refused with one line naming the file.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace mvcap {

constexpr unsigned kStoredPrecomputeVersion = 1;

/// The inputs key of a harmonic basis: SHA-256 (lowercase hex) of the scan's vertices (#V x 3,
/// metres, as doubles), its faces and the marker vertex indices (in marker order), with the
/// format version, and the rotation regions (GuidedDeformation::Options::rotation_regions,
/// #V entries) when not empty. Two precomputes with the same key have the same basis.
std::string HarmonicBasisKey(const Eigen::MatrixX3d& scan_V, const Eigen::MatrixX3i& scan_F,
                             const std::vector<int>& scan_markers,
                             const std::vector<int>& rotation_regions = {});

/// Writes `basis` with `key` to `path` (a temporary name beside it, then renamed). False with
/// one line naming the file when it cannot be written.
bool WriteStoredHarmonicBasis(const std::string& path, const std::string& key,
                              const Eigen::MatrixXd& basis, std::string* error);

/// Reads a basis written by WriteStoredHarmonicBasis and checks that it was made for `key`.
/// False with one line "PATH: ..." when it cannot be read, is not such a file, has another
/// format version, fails its content hash or was made for other inputs.
bool ReadStoredHarmonicBasis(const std::string& path, const std::string& key,
                             Eigen::MatrixXd* basis, std::string* error);

}  // namespace mvcap
