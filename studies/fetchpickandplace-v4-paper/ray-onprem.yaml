# A Ray cluster on machines you have (the `local` provider: a list of hosts reachable by SSH):
#
#   ray up studies/fetchpickandplace-v4-paper/ray-onprem.yaml
#   ray attach studies/fetchpickandplace-v4-paper/ray-onprem.yaml  # then, on the head:
#   cd ~/rewardc && .venv/bin/rewardc sweep --study studies/fetchpickandplace-v4-paper/study.toml \
#       --backend ray --address auto --out /shared/fetchpickandplace-v4-paper
#   ray down studies/fetchpickandplace-v4-paper/ray-onprem.yaml
#
# Fill in: the hosts, the SSH user and key, and make /shared a file system every host mounts
# (NFS or similar): --out must be on it. Set --num-cpus in worker_start_ray_commands to the
# physical cores of a worker (the runs use one torch thread each); 25 runs need 25 slots in all.
cluster_name: rewardc-onprem

provider:
    type: local
    head_ip: 192.168.1.10
    worker_ips: [192.168.1.11, 192.168.1.12]

auth:
    ssh_user: rewardc
    ssh_private_key: ~/.ssh/id_ed25519

max_workers: 2
upscaling_speed: 1.0
idle_timeout_minutes: 10

file_mounts:
    "~/rewardc": "."
rsync_exclude:
    - "**/.git"
    - ".venv"
    - "target"

setup_commands:
    - test -d /shared || (echo "mount the shared file system at /shared first" && exit 1)
    - command -v cargo || (curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal)
    - cd ~/rewardc && . $HOME/.cargo/env && make venv

head_start_ray_commands:
    - ~/rewardc/.venv/bin/ray stop
    - ulimit -n 65536; ~/rewardc/.venv/bin/ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml --num-cpus=0

worker_start_ray_commands:
    - ~/rewardc/.venv/bin/ray stop
    - ulimit -n 65536; ~/rewardc/.venv/bin/ray start --address=$RAY_HEAD_IP:6379 --num-cpus=16
