"""The tests' numerical tolerances, each with the reason for its size.

A tolerance is argued from the physics or from the arithmetic, never fitted to a result: each
is a bound on what two correct computations may differ by, with a margin of about ten. The
digest tests argue theirs per state, from fmax and the spectrum (``tests/test_digest.py``).
Thresholds that are themselves the claim of a test (an error that must fall, a p-value that
must be small) stay in the test beside their reason.
"""

# --- one quantity computed two ways -------------------------------------------------------

#: Relative difference of one quantity computed two ways in double precision, a few to a few
#: hundred operations apart (an energy summed in another order, a product of rounded factors,
#: a unit conversion and back): a few hundred eps = 2.2e-16, with room. Also the absolute
#: tolerance of such a quantity of order one (a position, a distance, an eigenvalue).
ROUNDING = 1e-12
#: Absolute floor beside :data:`ROUNDING` for a quantity that may be near zero (an energy
#: difference): a few ulps of the O(1) terms it is made of.
ROUNDING_FLOOR = 1e-15
#: Two backward-stable symmetric eigensolvers on one matrix D: each eigenvalue within a few
#: eps ||D||; this many eps times max |lambda|.
EIGENSOLVER_EPS = 64
#: Eigenvalues of one packing with its equal disks relabelled or mirrored: the mirror rounds
#: each coordinate by ulp(width) ~ 1e-15 and the eigenvalues move by at most 64 times that
#: (the Lipschitz bound of ``tests/test_digest.py``), plus the solver's rounding (about 1e-15):
#: 1e-13; this leaves a thousandfold margin and is still far below any spectral gap between
#: states (1e-6, the spectral key's tolerance).
SYMMETRY_EIGEN_ATOL = 1e-10
#: Zero modes of a free cluster's Hessian, relative to its largest eigenvalue: an exact zero
#: mode (a translation) is found at a few eps ||H|| ~ 1e-15 relative, a stiff one at 1e-3 or
#: more in these configurations.
ZERO_MODE_RTOL = 1e-10

# --- finite differences -------------------------------------------------------------------

#: Forces against minus the central differences (h = 1e-7) of an independent energy: the
#: truncation error h^2 V''' / 6 vanishes inside a contact (the law is quadratic in r) and
#: rounding leaves about eps V / h ~ 1e-9 per term with V = O(1); a disk's few contacts add up.
FD_FORCE_ATOL = 1e-7
#: The pair and wall laws against central differences at h = 1e-5: rounding alone (no
#: truncation, as above), eps V / h ~ 1e-11 for the force and eps V / h^2 ~ 1e-6 for the
#: stiffness; these leave a factor of about ten (times eps_w for a wall).
FD_LAW_FORCE_ATOL = 1e-9
FD_LAW_STIFFNESS_ATOL = 1e-5
#: The Hessian against central differences (h = 1e-6) of the forces, relative to max(1, |H|):
#: the forces are linear in the overlap inside a contact and their rounding over h leaves
#: eps F / h ~ 1e-10; the curvature of r(x) adds h |H'| ~ 1e-6 * 1e-3 at these separations.
FD_HESSIAN_RTOL = 1e-8

# --- converged packings -------------------------------------------------------------------

#: A relaxed packing against its analytic rest positions: every force below fmax = 1e-14, so
#: the packing lies within fmax / k of the exact balance, k the softest contact's stiffness
#: (a pair, 1 / s^2 >= 0.64: 1.6e-14; a floor contact, eps_w / a^2 >= 5: 2e-15), plus the
#: rounding of a coordinate of order one.
ANALYTIC_REST_ATOL = 1e-13
#: The net force of an analytic balance point as computed: terms of order g ~ 2e-3 and of order
#: one cancel, each good to ulp(1) = 2.2e-16.
ANALYTIC_BALANCE = 1e-15
#: Non-rattler positions of two relaxations of one trial (the Newton finish and plain MD), each
#: stopped below fmax = 1e-14: two balanced points of one network differ by about
#: fmax / lambda_min (the softest stiff eigenvalue, about 1e-4): 1e-10. Far below any distinct
#: state (Delta R* = 0.01).
SAME_PACKING = 1e-9
#: Delta R within one state (its spread), and between the packings of one network from one
#: protocol: balanced points of one network agree to :data:`SAME_PACKING`; this is far above
#: that and far below Delta R* = 0.01.
STATE_SPREAD = 1e-6
#: Delta R between a packing and a copy with Gaussian noise of at most 1e-5 per coordinate:
#: sqrt(2 N) sigma <= 4.5e-5 at N = 10.
NOISY_COPY = 1e-4

# --- dynamics -----------------------------------------------------------------------------

#: Relative energy drift of undamped velocity Verlet at dt = 0.01 on the model's contacts
#: (omega^2 <= 8): bounded by about (omega dt)^2 / 8 = 1e-4, and it does not grow.
VERLET_ENERGY_RTOL = 1e-4
#: A stage of whole steps against its length in seconds: a stage of thousands of steps of its
#: own dt misses its seconds by at most half a step, below 1.5e-4 relative here.
WHOLE_STEPS_RTOL = 1e-3

# --- statistics ---------------------------------------------------------------------------

#: Level of the seeded two-sample tests (Kolmogorov-Smirnov): under the null a p-value is
#: uniform, so a correct sampler fails once in a thousand seeds; each such test also shows a
#: biased sampler below it (power).
P_LEVEL = 1e-3
