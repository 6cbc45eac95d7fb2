# A Ray cluster on AWS for the paper-scale study (`ray up` style):
#
#   ray up studies/fetchpickandplace-v4-paper/ray-aws.yaml
#   ray attach studies/fetchpickandplace-v4-paper/ray-aws.yaml     # then, on the head node:
#   cd ~/rewardc && .venv/bin/rewardc sweep --study studies/fetchpickandplace-v4-paper/study.toml \
#       --backend ray --address auto --out /shared/fetchpickandplace-v4-paper
#   ray down studies/fetchpickandplace-v4-paper/ray-aws.yaml
#
# Fill in: the region, an Ubuntu 22.04 AMI of that region (ImageId), and an EFS file system
# (EFS_ID) in the cluster's VPC that the security group lets the nodes mount (NFS, port 2049):
# every run reads its reward copy and writes its run directory under --out, so --out must be on
# this shared file system. The runs use one CPU each (torch with one thread); the workers below
# give 2 x 16 = 32 slots for the 25 runs, one per physical core (Ray's CPU count is set to the
# cores, not the hyperthreads).
cluster_name: rewardc-pickandplace
max_workers: 2
upscaling_speed: 1.0
idle_timeout_minutes: 10

provider:
    type: aws
    region: us-east-1
    availability_zone: us-east-1a
    cache_stopped_nodes: false

auth:
    ssh_user: ubuntu

available_node_types:
    head:
        # The head schedules and holds nothing heavy: no runs on it.
        resources: {"CPU": 0}
        node_config:
            InstanceType: m6i.large
            ImageId: ami-REPLACE-WITH-UBUNTU-22.04
            BlockDeviceMappings:
                - DeviceName: /dev/sda1
                  Ebs:
                      VolumeSize: 100
    worker:
        min_workers: 2
        max_workers: 2
        # c6i.8xlarge: 32 vCPUs = 16 cores, 64 GB (a run's 1 M-transition replay buffer is ~0.5 GB,
        # each checkpoint pickles it).
        resources: {"CPU": 16}
        node_config:
            InstanceType: c6i.8xlarge
            ImageId: ami-REPLACE-WITH-UBUNTU-22.04
            BlockDeviceMappings:
                - DeviceName: /dev/sda1
                  Ebs:
                      VolumeSize: 100

head_node_type: head

# The checkout this file is in, on every node (rsync'd by `ray up`).
file_mounts:
    "~/rewardc": "."
rsync_exclude:
    - "**/.git"
    - ".venv"
    - "target"

setup_commands:
    - sudo apt-get update -y && sudo apt-get install -y python3.11 python3.11-venv build-essential nfs-common curl
    - command -v cargo || (curl -sSf https://sh.rustup.rs | sh -s -- -y --profile minimal)
    - sudo mkdir -p /shared && (mountpoint -q /shared || sudo mount -t nfs4 -o nfsvers=4.1 EFS_ID.efs.us-east-1.amazonaws.com:/ /shared) && sudo chown ubuntu /shared
    # The pinned environment, Ray included, and the compiled extension (`make venv`).
    - cd ~/rewardc && . $HOME/.cargo/env && make venv PYTHON=python3.11

head_start_ray_commands:
    - ~/rewardc/.venv/bin/ray stop
    - ulimit -n 65536; ~/rewardc/.venv/bin/ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml --num-cpus=0

worker_start_ray_commands:
    - ~/rewardc/.venv/bin/ray stop
    - ulimit -n 65536; ~/rewardc/.venv/bin/ray start --address=$RAY_HEAD_IP:6379 --num-cpus=16
