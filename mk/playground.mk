# The JAX simulator stack (python/requirements-jax.txt: MuJoCo Playground,
# mujoco-mjx, Brax, mujoco-menagerie) in .venv, on top of the main pins and
# the bench pins (jax/jaxlib). One MuJoCo (requirements.txt) serves both
# Gymnasium-Robotics and Playground, so there is no second environment.
#
#   make test-playground      rewardc.mujoco, rewardc.wrap and rewardc.playground
#                             on MuJoCo state; every rewards/playground file
#                             against its env's own reward function on states
#                             of CPU MuJoCo (no MJX step compiled); the
#                             PendulumSwingup rollout of with_reward's jitted
#                             step; a few iterations of Brax PPO (its
#                             evaluation matches CartpoleBalance's)
#   make test-playground-all  the same and the tests marked `extended`: the
#                             with_reward rollouts of the other seven envs
#
# Compiling each env's MJX step is nearly all the time (about a minute of CPU
# per env), so `make test-playground` rolls out one env through the jitted
# step and checks all eight files on CPU states (docs/playground.md has the
# measured times).
#
# The Menagerie envs (PandaPickCube, ...) are not tested: Playground clones
# the Menagerie from GitHub, and PyPI's mujoco-menagerie (pinned) holds only
# a registry that downloads each robot from GitHub too (docs/backends.md).

PLAYGROUND_STAMP := $(VENV)/.playground-installed

.PHONY: test-playground test-playground-all

$(PLAYGROUND_STAMP): python/requirements-jax.txt python/requirements.txt python/requirements-bench.txt $(VENV)/.installed
	$(PIP_INSTALL) -r python/requirements-jax.txt -c python/requirements.txt -c python/requirements-bench.txt
	touch $@

test-playground: $(PLAYGROUND_STAMP) $(VENV)/.built
	$(PY) -m pytest python/playground_tests -q -p no:cacheprovider -m "not extended"

test-playground-all: $(PLAYGROUND_STAMP) $(VENV)/.built
	$(PY) -m pytest python/playground_tests -q -p no:cacheprovider --durations=20

# In `make test`: the stack installs in the first lane (beside the Rust build). The tests
# took 2 min 47 s here at a low load; the CPU-state check of all eight files adds about 30 s
# of CPU (docs/playground.md).
ENV_LANE += $(PLAYGROUND_STAMP)
TEST_EXTRA += test-playground
