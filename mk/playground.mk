# The JAX simulator stack (python/requirements-jax.txt: MuJoCo Playground,
# mujoco-mjx, Brax, mujoco-menagerie) in .venv, on top of the main pins and
# the bench pins (jax/jaxlib). One MuJoCo (requirements.txt) serves both
# Gymnasium-Robotics and Playground, so there is no second environment.
#
#   make test-playground      rewardc.mujoco, rewardc.wrap and rewardc.playground
#                             on MuJoCo state, PendulumSwingup's .reward against
#                             the env's own reward, and a few iterations of Brax
#                             PPO (its evaluation matches CartpoleBalance's)
#   make test-playground-all  the same and the tests marked `extended`: every
#                             other rewards/playground file against its env
#
# Compiling each env's MJX step is nearly all the time (about a minute of CPU
# per env), so `make test-playground` rolls out one env (docs/playground.md
# has the measured times).
#
# The Menagerie envs (PandaPickCube, ...) are not tested: Playground clones
# the Menagerie from GitHub, and PyPI's mujoco-menagerie (pinned) holds only
# a registry that downloads each robot from GitHub too (docs/backends.md).

PLAYGROUND_STAMP := $(VENV)/.playground-installed

.PHONY: test-playground test-playground-all

$(PLAYGROUND_STAMP): python/requirements-jax.txt python/requirements.txt python/requirements-bench.txt $(VENV)/.installed
	$(VENV)/bin/pip install --disable-pip-version-check -q -r python/requirements-jax.txt \
	  -c python/requirements.txt -c python/requirements-bench.txt
	touch $@

test-playground: $(PLAYGROUND_STAMP) $(VENV)/.built
	$(PY) -m pytest python/playground_tests -q -p no:cacheprovider -m "not extended"

test-playground-all: $(PLAYGROUND_STAMP) $(VENV)/.built
	$(PY) -m pytest python/playground_tests -q -p no:cacheprovider --durations=20

# In `make test`: the stack installs in the first lane (beside the Rust build), and the
# tests took 2 min 47 s here (docs/playground.md).
ENV_LANE += $(PLAYGROUND_STAMP)
TEST_EXTRA += test-playground
