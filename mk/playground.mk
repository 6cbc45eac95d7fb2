# The JAX simulator stack (python/requirements-jax.txt: MuJoCo Playground,
# mujoco-mjx, Brax, mujoco-menagerie) in .venv, on top of the main pins and
# the bench pins (jax/jaxlib). One MuJoCo (requirements.txt) serves both
# Gymnasium-Robotics and Playground, so there is no second environment.
#
#   make test-playground   rewardc.mujoco, rewardc.playground, the shipped
#                          rewards/playground files against the envs' own
#                          rewards, and a few iterations of Brax PPO
#
# The Menagerie envs (PandaPickCube, ...) are not tested: Playground clones
# the Menagerie from GitHub, and PyPI's mujoco-menagerie (pinned) holds only
# a registry that downloads each robot from GitHub too (docs/backends.md).

PLAYGROUND_STAMP := $(VENV)/.playground-installed

.PHONY: test-playground

$(PLAYGROUND_STAMP): python/requirements-jax.txt python/requirements.txt python/requirements-bench.txt $(VENV)/.installed
	$(VENV)/bin/pip install --disable-pip-version-check -q -r python/requirements-jax.txt \
	  -c python/requirements.txt -c python/requirements-bench.txt
	touch $@

test-playground: $(PLAYGROUND_STAMP) $(VENV)/.built
	$(PY) -m pytest python/playground_tests -q -p no:cacheprovider

# Not yet in TEST_EXTRA: added once `make test-playground` has passed here (docs/playground.md).
