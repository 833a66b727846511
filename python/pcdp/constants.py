"""The numbers of the observation and action contract, importable without torch or the extension.

Lattice offsets are ``-MAX_OFFSET..=MAX_OFFSET`` per axis (one step is ``LATTICE_M`` metres); the
25 offsets of a node's neighbourhood are numbered ``k = (a1 + 2) * 5 + (a0 + 2)`` (``SELF_OFFSET``
is the node itself); an encoded step is ``ACTION_DIM`` values (two 5-way one-hots) and the current
action sits at index ``CURRENT_STEP`` of a window. See :mod:`pcdp.actions`.
"""

#: Lattice offsets per axis, in lattice steps (one step is ``LATTICE_M`` metres).
MAX_OFFSET = 2
#: Values of one offset component.
NUM_BINS = 2 * MAX_OFFSET + 1
#: Dimension of one encoded step (two one-hots).
ACTION_DIM = 2 * NUM_BINS
#: Side of a map cell in metres (DARE's 0.4 m).
CELL_SIZE_M = 0.4
#: Lattice spacing in cells and in metres.
NODE_SPACING_CELLS = 10
LATTICE_M = 4.0
#: Feature scale of ``dx``, ``dy`` in the observation (``dx / 192 m``).
FEATURE_SCALE_M = 192.0
#: Offsets of a node's 5 x 5 neighbourhood (the ``Discrete(25)`` actions).
NUM_OFFSETS = NUM_BINS * NUM_BINS
#: The stay offset ``(0, 0)``.
SELF_OFFSET = NUM_OFFSETS // 2
#: The current action sits at index ``T_o - 1 = 1`` of the window.
CURRENT_STEP = 1
#: Observation frames per window (``T_o``) and predicted steps (``T_p``).
OBS_HORIZON = 2
PRED_HORIZON = 8
#: Node feature columns: ``dx``, ``dy``, ``utility``, ``guidepost``, ``occupancy``.
NODE_FEATURES = 5
#: ``utility`` is frontier points visible from the node divided by this.
UTILITY_SCALE = 39.0
#: The most thinned frontier points a node sees (so ``utility`` is at most this / 39): one per
#: 1.6 m bin within 16 m, at most 22 bins per axis.
MAX_VISIBLE_FRONTIERS = 22 * 22
#: Joint-selection names (``pcdp._core.Episode.step_candidates(selector=...)``).
SELECTORS = ("independent", "exhaustive", "branch_and_bound", "anytime")
#: Candidate scores (``step_candidates(score=...)``): the paper's, the predicted frontier gain, the
#: coverage route a candidate leaves (agents alone), and the same with the agents in turn.
SCORES = ("paper", "frontier_gain", "coverage_tour", "team_tour")
#: Side in metres of a generated map when none is given (the paper's evaluation maps).
DEFAULT_SIZE_M = 140.0
#: The coordination radius of the joint selection in metres (agents closer than it choose together).
COORDINATION_RADIUS_M = 25.0
#: The tools' sane bounds (``pcdp_run::bounds``): maps per run, agents per episode, decisions per
#: episode, demonstration episodes per planner, candidates per agent, the rotation size of
#: demonstration files in MB, and threads or processes one command starts.
MAX_MAPS = 100_000
MAX_AGENTS = 64
MAX_STEPS = 1_000_000
MAX_EPISODES_PER_PLANNER = 1_000_000
MAX_CANDIDATES = 256
MAX_ROTATE_MB = 1 << 20
MAX_THREADS = 1024
#: Demonstration runs: the default decision limit of an episode, the side in metres of their
#: generated maps, and the size in MB at which their files rotate by default.
DEMO_MAX_STEPS = 256
DEMO_SIZE_M = 100.0
DEFAULT_ROTATE_MB = 64
#: The most planner classes a model may name (``ModelConfig.planners``).
MAX_PLANNERS = 256
