"""FE matrices with a DOF map: the DOF map, the checks, and every reader with a refusal per bad input."""

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sparse

import fe_models
from jointdyn import fe
from jointdyn.fe import DofMap, FEMatrices, MatrixError
from jointdyn.fe import archive, calculix

# -- the DOF map ----------------------------------------------------------------------------------------------------


def test_dof_map_finds_nodes_by_label_and_name():
    dof_map = DofMap.from_pairs([(12, "x"), (12, "z"), (7, 1), (7, "rz")])
    assert dof_map.names() == ("n12.x", "n12.z", "n7.x", "n7.rz")
    assert dof_map.find("node 12 z") == 1 and dof_map.find("n7.rz") == 3 and dof_map.index(7, 1) == 2
    assert dof_map.find("NODE 7 X") == 2
    assert dof_map.label(3) == "node 7 rz"
    assert dof_map.take([3, 0]).names() == ("n7.rz", "n12.x")
    modal = dof_map.append(DofMap.generalised(2))
    assert modal.names()[-2:] == ("q1", "q2") and modal.find("q2") == 5


@pytest.mark.parametrize("label, message", [
    ("node 99 x", "unknown node 99"),
    ("node 12 y", "node 12 has no DOF in direction 'y'"),
    ("node 12 w", "direction must be one of x, y, z, rx, ry, rz"),
    ("12 x", "must be written 'node <id> <direction>'"),
    ("q1", "unknown generalised coordinate"),
])
def test_dof_map_refuses_unknown_dofs(label, message):
    dof_map = DofMap.from_pairs([(12, "x"), (12, "z")])
    with pytest.raises(ValueError, match=message):
        dof_map.find(label)


def test_dof_map_refuses_repeats_and_bad_directions():
    with pytest.raises(ValueError, match="lists node 3 x twice"):
        DofMap.from_pairs([(3, "x"), (4, "x"), (3, 1)])
    with pytest.raises(ValueError, match="directions must be components 1..6"):
        DofMap(np.array([1]), np.array([7]))
    with pytest.raises(ValueError, match="node ids must be >= 1"):
        DofMap(np.array([0]), np.array([1]))


def test_dof_map_file(tmp_path):
    path = tmp_path / "dofs.csv"
    path.write_text("node, direction\n# comment\n10, x\n10 3\n\n11,rz\n")
    assert fe.read_dof_map(path).names() == ("n10.x", "n10.z", "n11.rz")
    path.write_text("10, x\n10\n")
    with pytest.raises(ValueError, match="line 2: expected 'node, direction'"):
        fe.read_dof_map(path)
    path.write_text("10, up\n")
    with pytest.raises(ValueError, match="line 1: direction must be one of"):
        fe.read_dof_map(path)


# -- the checks -----------------------------------------------------------------------------------------------------


def _chain(n=6):
    """Spring chain fixed at one end: K tridiagonal (2, -1; last 1), M = I."""
    K = sparse.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tolil()
    K[n - 1, n - 1] = 1.0
    return sparse.identity(n, format="csr"), K.tocsr(), DofMap.from_pairs([(i + 1, "x") for i in range(n)])


def test_valid_matrices_are_kept_sparse_and_symmetrised():
    M, K, dof_map = _chain()
    K_upper_roundoff = K.copy().tolil()
    K_upper_roundoff[0, 1] = -1.0 + 1e-13
    matrices = FEMatrices(M, K_upper_roundoff, None, dof_map)
    assert sparse.isspmatrix_csr(matrices.stiffness)
    assert matrices.stiffness[0, 1] == matrices.stiffness[1, 0]


def test_singular_stiffness_is_accepted_negative_is_not():
    M, K, dof_map = _chain()
    free = K.tolil()
    free[0, 0] = 1.0  # free-free chain: one rigid-body mode, PSD
    FEMatrices(M, free, None, dof_map)
    with pytest.raises(MatrixError, match="`stiffness` must be positive semi-definite: it has 1 eigenvalue"):
        FEMatrices(M, free - 1e-6 * sparse.identity(6), None, dof_map)


def test_negative_eigenvalue_count_of_a_large_sparse_bar():
    """K - sigma M with omega_2^2 < sigma < omega_3^2 of the fixed-free bar has exactly 2 negative eigenvalues."""
    bar = fe_models.bar(20000)
    omega = fe_models.bar_omega(np.arange(1, 4))
    sigma = 0.5 * (omega[1] ** 2 + omega[2] ** 2)
    with pytest.raises(MatrixError, match="has 2 eigenvalue"):
        FEMatrices(bar.mass, bar.stiffness - sigma * bar.mass, None, bar.dof_map)


def test_indefinite_and_singular_mass_are_refused():
    M, K, dof_map = _chain()
    indefinite = sparse.identity(6, format="lil")
    indefinite[2, 3] = indefinite[3, 2] = 2.0  # block [[1, 2], [2, 1]] has eigenvalue -1; not diagonally dominant
    with pytest.raises(MatrixError, match="`mass` must be positive definite: its L D L\\^T factorisation has 1"):
        FEMatrices(indefinite, K, None, dof_map)
    singular = sparse.identity(6, format="lil")
    singular[2, 3] = singular[3, 2] = 1.0
    with pytest.raises(MatrixError, match="`mass` must be positive definite"):
        FEMatrices(singular, K, None, dof_map)
    with pytest.raises(MatrixError, match="`mass` must be positive definite: diagonal entry 4"):
        FEMatrices(sparse.diags([1.0, 1, 1, 1, 0, 1]), K, None, dof_map)


@pytest.mark.parametrize("change, error, message", [
    (lambda M, K: (M, K + sparse.csr_matrix(([0.5], ([0], [1])), shape=K.shape)), MatrixError,
     "`stiffness` must be symmetric: entries \\(0, 1\\) and \\(1, 0\\) differ"),
    (lambda M, K: (M, K.astype(complex) + 1j * sparse.identity(6)), MatrixError, "`stiffness` must be real"),
    (lambda M, K: (M * np.nan, K), MatrixError, "`mass` must contain only finite numbers"),
    (lambda M, K: (M, K * np.inf), MatrixError, "`stiffness` must contain only finite numbers"),
    (lambda M, K: (M[:5, :5], K), MatrixError, "`mass` is 5 x 5 but the DOF map has 6 DOFs"),
    (lambda M, K: (M, K[:, :5]), MatrixError, "`stiffness` must be square"),
    (lambda M, K: (M, [["a"] * 6] * 6), TypeError, "`stiffness` must be a numeric matrix"),
])
def test_bad_matrices_are_refused(change, error, message):
    M, K, dof_map = _chain()
    mass, stiffness = change(M, K)
    with pytest.raises(error, match=message):
        FEMatrices(mass, stiffness, None, dof_map)


def test_complex_dtype_with_zero_imaginary_part_is_real():
    M, K, dof_map = _chain()
    matrices = FEMatrices(M.astype(complex), K, None, dof_map)
    assert matrices.mass.dtype == np.float64


def test_rayleigh_damping():
    M, K, dof_map = _chain()
    matrices = FEMatrices(M, K, None, dof_map).with_rayleigh_damping(0.1, 0.01)
    np.testing.assert_allclose(matrices.damping.toarray(), 0.1 * M.toarray() + 0.01 * K.toarray())
    with pytest.raises(ValueError, match="`mass_proportional_damping` must be a non-negative number"):
        FEMatrices(M, K, None, dof_map).with_rayleigh_damping(-1.0, 0.0)


# -- one writer per format, and every reader refuses every bad input --------------------------------------------------

N = 6


def _write_mtx(tmp_path, M, K, dof_map):
    scipy.io.mmwrite(tmp_path / "M.mtx", M)
    scipy.io.mmwrite(tmp_path / "K.mtx", K)
    (tmp_path / "dofs.csv").write_text("".join(f"{n}, {d}\n" for n, d in zip(dof_map.nodes, dof_map.directions)))
    return lambda: fe.read_matrix_market(tmp_path / "M.mtx", tmp_path / "K.mtx", tmp_path / "dofs.csv")


def _write_mat(tmp_path, M, K, dof_map):
    scipy.io.savemat(tmp_path / "m.mat", {"M": sparse.csc_matrix(M), "K": K if not sparse.issparse(K) else
                                          sparse.csc_matrix(K),
                                          "dofs": np.column_stack([dof_map.nodes, dof_map.directions])})
    return lambda: fe.read_matlab(tmp_path / "m.mat", dof_map="dofs")


def _write_calculix(tmp_path, M, K, dof_map):
    for suffix, matrix in ((".sti", K), (".mas", M)):
        coo = sparse.coo_matrix(matrix)
        upper = coo.row <= coo.col
        lines = [f"{r + 1} {c + 1} {v:.17g}" for r, c, v in zip(coo.row[upper], coo.col[upper], coo.data[upper])]
        if not np.allclose(sparse.tril(matrix, -1).toarray(), sparse.triu(matrix, 1).T.toarray()):
            lines += [f"{r + 1} {c + 1} {v:.17g}" for r, c, v in zip(coo.row[~upper], coo.col[~upper], coo.data[~upper])]
        (tmp_path / f"job{suffix}").write_text("\n".join(lines) + "\n")
    (tmp_path / "job.dof").write_text("".join(f"{n}.{d}\n" for n, d in zip(dof_map.nodes, dof_map.directions)))
    return lambda: fe.read_calculix(tmp_path / "job")


def _write_npz(tmp_path, M, K, dof_map):
    np.savez(tmp_path / "a.npz", format=np.array(archive.FORMAT), mass=sparse.csr_matrix(M).toarray(),
             stiffness=sparse.csr_matrix(K).toarray(), dof_nodes=dof_map.nodes, dof_directions=dof_map.directions)
    return lambda: fe.read_npz(tmp_path / "a.npz")[0]


def _write_op4(tmp_path, M, K, dof_map):
    pytest.importorskip("pyNastran", reason="pyNastran (the `op4` extra) is not installed; it needs numpy < 2")
    from pyNastran.op2.result_objects.matrix import Matrix
    from pyNastran.op4.op4 import write_op4

    matrices = {"MAA": Matrix("MAA", 6, sparse.coo_matrix(M)), "KAA": Matrix("KAA", 6, sparse.csr_matrix(K).toarray())}
    write_op4(str(tmp_path / "m.op4"), matrices, is_binary=False)
    (tmp_path / "dofs.csv").write_text("".join(f"{n}, {d}\n" for n, d in zip(dof_map.nodes, dof_map.directions)))
    return lambda: fe.read_nastran_op4(tmp_path / "m.op4", "MAA", "KAA", dof_map=tmp_path / "dofs.csv")


WRITERS = {"mtx": _write_mtx, "mat": _write_mat, "calculix": _write_calculix, "npz": _write_npz, "op4": _write_op4}


def _spd():
    M, K, _ = _chain(N)
    M = M + sparse.diags(np.linspace(0.0, 0.5, N))
    return M.tocsr(), K.tocsr(), DofMap.from_pairs([(100 + i // 3, "xyz"[i % 3]) for i in range(N)])


@pytest.mark.parametrize("reader", WRITERS)
def test_every_reader_round_trips(tmp_path, reader):
    M, K, dof_map = _spd()
    matrices = WRITERS[reader](tmp_path, M, K, dof_map)()
    np.testing.assert_allclose(matrices.mass.toarray(), M.toarray(), rtol=1e-15)
    np.testing.assert_allclose(matrices.stiffness.toarray(), K.toarray(), rtol=1e-15)
    assert matrices.dof_map.names() == dof_map.names()
    assert matrices.dof_map.find("node 101 y") == 4


BAD_INPUTS = {
    "non-symmetric": (lambda M, K: (M, (K + sparse.csr_matrix(([0.5], ([0], [1])), shape=K.shape)).tocsr()),
                      "`stiffness` must be symmetric"),
    "indefinite mass": (lambda M, K: (M - 1.2 * sparse.diags(M.diagonal()), K), "`mass` must be positive definite"),
    "negative stiffness": (lambda M, K: (M, (K - 0.9 * sparse.identity(N)).tocsr()),
                           "`stiffness` must be positive semi-definite"),
    "NaN": (lambda M, K: (M, K.multiply(np.where(np.eye(N) > 0, np.nan, 1.0)).tocsr()),
            "`stiffness` must contain only finite numbers"),
    "inf": (lambda M, K: (M.multiply(np.where(np.eye(N) > 0, np.inf, 1.0)).tocsr(), K),
            "`mass` must contain only finite numbers"),
    "complex": (lambda M, K: (M, (K.astype(complex) + 1j * sparse.identity(N)).tocsr()), "`stiffness` must be real"),
    "shape mismatch": (lambda M, K: (M[:N - 1, :N - 1].tocsr(), K), "mass"),
}
#: Inputs a format cannot hold (its file has no place for them): complex numbers in CalculiX's text files.
CANNOT_HOLD = {("calculix", "complex"), ("npz", "complex")}
#: Where the file itself is refused first: pyNastran writes inf as "INF", which an OP4 reader cannot parse.
REFUSED_AS_FILE = {("op4", "inf"): "cannot read m.op4 as a Nastran OP4 file"}


@pytest.mark.parametrize("bad", BAD_INPUTS)
@pytest.mark.parametrize("reader", WRITERS)
def test_every_reader_refuses_every_bad_input(tmp_path, reader, bad):
    if (reader, bad) in CANNOT_HOLD:
        pytest.skip(f"a {reader} file cannot hold {bad} entries")
    M, K, dof_map = _spd()
    change, message = BAD_INPUTS[bad]
    message = REFUSED_AS_FILE.get((reader, bad), message)
    mass, stiffness = change(M, K)
    with pytest.raises((ValueError, TypeError), match=message) as info:
        WRITERS[reader](tmp_path, mass, stiffness, dof_map)()
    assert "\n" not in str(info.value)


# -- format details ---------------------------------------------------------------------------------------------------


def test_matlab_missing_variable_lists_those_present(tmp_path):
    M, K, dof_map = _spd()
    scipy.io.savemat(tmp_path / "m.mat", {"Mass": M, "K": K})
    with pytest.raises(ValueError, match="has no variable 'M' for `mass`; its variables are \\['K', 'Mass'\\]"):
        fe.read_matlab(tmp_path / "m.mat")
    matrices = fe.read_matlab(tmp_path / "m.mat", mass="Mass")
    assert matrices.dof_map.names() == tuple(f"q{k}" for k in range(1, N + 1))


def test_matlab_bad_dof_map_and_v73_files(tmp_path):
    M, K, _ = _spd()
    scipy.io.savemat(tmp_path / "m.mat", {"M": M, "K": K, "dofs": np.ones((N, 3))})
    with pytest.raises(ValueError, match="DOF map variable `dofs` must be an n_dof x 2 numeric array"):
        fe.read_matlab(tmp_path / "m.mat", dof_map="dofs")
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64".ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM"
    (tmp_path / "v73.mat").write_bytes(header + b"\x00" * 512)
    with pytest.raises(ValueError, match="MATLAB v7.3 \\(HDF5\\) file, which is not read"):
        fe.read_matlab(tmp_path / "v73.mat")


def test_matrix_market_symmetric_and_dense_storage(tmp_path):
    M, K, dof_map = _spd()
    scipy.io.mmwrite(tmp_path / "K.mtx", K, symmetry="symmetric")
    scipy.io.mmwrite(tmp_path / "M.mtx", M.toarray())  # array (dense) format
    matrices = fe.read_matrix_market(tmp_path / "M.mtx", tmp_path / "K.mtx", dof_map)
    np.testing.assert_array_equal(matrices.stiffness.toarray(), K.toarray())
    (tmp_path / "bad.mtx").write_text("not matrix market\n")
    with pytest.raises(ValueError, match="cannot read `stiffness` file bad.mtx as Matrix Market"):
        fe.read_matrix_market(tmp_path / "M.mtx", tmp_path / "bad.mtx", dof_map)


def test_calculix_files(tmp_path):
    M, K, dof_map = _spd()
    _write_calculix(tmp_path, M, K, dof_map)
    (tmp_path / "job.dof").write_text("100.1\n100.0\n")
    with pytest.raises(ValueError, match="line 2: direction 0 of node 100 is not a displacement or rotation"):
        fe.read_calculix(tmp_path / "job")
    (tmp_path / "job.dof").write_text("100.1\n100.2\n")
    with pytest.raises(ValueError, match="indices outside 1..2"):
        fe.read_calculix(tmp_path / "job")
    with pytest.raises(ValueError, match="does not exist"):
        fe.read_calculix(tmp_path / "nojob")


CALCULIX_DAT = """
     E I G E N V A L U E   O U T P U T

 MODE NO    EIGENVALUE                       FREQUENCY
                                     REAL PART            IMAGINARY PART
                           (RAD/TIME)      (CYCLES/TIME     (RAD/TIME)

      1   0.6088164E+06   0.7802669E+03   0.1241833E+03   0.0000000E+00
      2   0.6503515E+07   0.2550199E+04   0.4058768E+03   0.0000000E+00

     P A R T I C I P A T I O N   F A C T O R S

MODE NO.   X-COMPONENT     Y-COMPONENT     Z-COMPONENT     X-ROTATION      Y-ROTATION      Z-ROTATION

      1  -0.1439956E-19   0.9460162E-04   0.5812313E-05  -0.4439465E-04  -0.9023390E-05   0.1468653E-03
"""


def test_calculix_frequencies(tmp_path):
    (tmp_path / "job.dat").write_text(CALCULIX_DAT)
    np.testing.assert_array_equal(calculix.read_frequencies(tmp_path / "job.dat"), [780.2669, 2550.199])
    (tmp_path / "empty.dat").write_text("nothing\n")
    with pytest.raises(ValueError, match="has no eigenvalue output"):
        calculix.read_frequencies(tmp_path / "empty.dat")


@pytest.mark.parametrize("dense", [True, False])
def test_archive_round_trip(tmp_path, dense):
    M, K, dof_map = _spd()
    matrices = FEMatrices(M, K, 0.01 * K, dof_map, source="test")
    archive.write_npz(tmp_path / "a.npz", matrices, info={"omega": [1.0, 2.0], "label": "x"}, dense=dense)
    assert archive.is_archive(tmp_path / "a.npz")
    back, info = archive.read_npz(tmp_path / "a.npz")
    for name in ("mass", "stiffness", "damping"):
        np.testing.assert_array_equal(getattr(back, name).toarray(), getattr(matrices, name).toarray())
    assert back.dof_map.names() == dof_map.names() and back.source == "test"
    assert info["omega"].tolist() == [1.0, 2.0] and str(info["label"]) == "x"
    np.savez(tmp_path / "plain.npz", K=K.toarray())
    assert not archive.is_archive(tmp_path / "plain.npz")
    with pytest.raises(ValueError, match="is not a jointdyn FE archive"):
        archive.read_npz(tmp_path / "plain.npz")


def test_op4_symmetric_triangle_is_completed(tmp_path):
    """A hand-written ASCII OP4 (independent of pyNastran's writer): form 6 stored as its upper triangle."""
    pytest.importorskip("pyNastran", reason="pyNastran (the `op4` extra) is not installed; it needs numpy < 2")
    lines = ["       2       2       6       2KAA     1P,3E23.16",
             "       1       1       1", " 2.0000000000000000E+00",
             "       2       1       2", "-1.0000000000000000E+00 1.0000000000000000E+00",
             "       3       1       1", " 1.0000000000000000E+00",
             "       2       2       6       2MAA     1P,3E23.16",
             "       1       1       1", " 1.0000000000000000E+00",
             "       2       2       1", " 3.0000000000000000E+00",
             "       3       1       1", " 1.0000000000000000E+00"]
    (tmp_path / "t.op4").write_text("\n".join(lines) + "\n")
    matrices = fe.read_nastran_op4(tmp_path / "t.op4", "MAA", "KAA")
    np.testing.assert_array_equal(matrices.stiffness.toarray(), [[2.0, -1.0], [-1.0, 1.0]])
    np.testing.assert_array_equal(matrices.mass.toarray(), [[1.0, 0.0], [0.0, 3.0]])
    with pytest.raises(ValueError, match="has no matrix 'BAA' for `damping`; its matrices are \\['KAA', 'MAA'\\]"):
        fe.read_nastran_op4(tmp_path / "t.op4", "MAA", "KAA", damping="BAA")
