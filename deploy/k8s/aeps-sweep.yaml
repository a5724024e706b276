# aeps-sweep.yaml: a sharded AEPS sweep on Kubernetes, as an Indexed Job. NOT TESTED
# here (no cluster in CI); .ci/slurm-test tests the same script under a real Slurm.
#
# Three steps, each a Job, applied in order (Kubernetes has no job dependencies):
#
#   1. aeps-sweep-prepare   `aeps-cli sweep ... --emit slurm`: validates the grid and
#                           writes the variants, sweep.json and the task script
#                           /data/sweep/slurm/aeps-sweep.sbatch onto the shared volume.
#   2. aeps-sweep-shards    an Indexed Job with one completion per (variant, shard):
#                           pod JOB_COMPLETION_INDEX = t runs shard t % SHARDS + 1 of
#                           variant t / SHARDS (`bash aeps-sweep.sbatch task` reads
#                           JOB_COMPLETION_INDEX exactly as it reads SLURM_ARRAY_TASK_ID
#                           under Slurm). With one variant, the completion index is the
#                           shard number less one: index 0 runs --shard 1/N.
#   3. aeps-sweep-merge     `bash aeps-sweep.sbatch merge`: `aeps-cli merge` per variant,
#                           then `aeps-cli sweep --collect` (writes sweep.csv, prints
#                           the table; `kubectl logs job/aeps-sweep-merge`).
#
#   kubectl apply -f deploy/k8s/aeps-sweep.yaml -l aeps-step=storage
#   kubectl apply -f deploy/k8s/aeps-sweep.yaml -l aeps-step=prepare
#   kubectl wait --for=condition=complete --timeout=10m job/aeps-sweep-prepare
#   kubectl apply -f deploy/k8s/aeps-sweep.yaml -l aeps-step=shards
#   kubectl wait --for=condition=complete --timeout=24h job/aeps-sweep-shards
#   kubectl apply -f deploy/k8s/aeps-sweep.yaml -l aeps-step=merge
#
# What to adapt:
#   - image: one with the repository at /opt/aeps (scenarios/, models/) and aeps-cli
#     at /usr/local/bin/aeps-cli, e.g. built with
#     `cargo install --path crates/aeps-cli --root /usr/local` on top of a copy of the repo.
#   - the sweep (prepare's args) and, to match it, the shards Job's `completions`:
#     variants x --shards (the `#SBATCH --array=0-<T-1>` line of the emitted script
#     says T). `parallelism` is how many pods run at once.
#   - the volume: every pod writes to /data/sweep, so the claim must be ReadWriteMany
#     (NFS, CephFS, ...) unless all pods land on one node.
#   - resources: each pod runs `aeps-cli run --threads THREADS` (--threads of prepare;
#     1 by default): request that many CPUs.
# Results equal a local `aeps-cli sweep` of the same grid byte for byte (run.json aside).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: aeps-runs
  labels: {app: aeps-sweep, aeps-step: storage}
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: aeps-sweep-prepare
  labels: {app: aeps-sweep, aeps-step: prepare}
spec:
  backoffLimit: 0
  template:
    metadata:
      labels: {app: aeps-sweep}
    spec:
      restartPolicy: Never
      containers:
        - name: prepare
          image: registry.example.invalid/aeps:latest
          workingDir: /opt/aeps            # relative paths (scenarios/, models/) start here
          command: [aeps-cli]
          # 2 variants x 4 shards = 8 completions below. --force: a re-run overwrites.
          args: [sweep, scenarios/high.toml, --set, "world.vehicle_count=10,20",
                 --trials, "200", --shards, "4", --threads, "1",
                 --emit, slurm, --out, /data/sweep, --force]
          volumeMounts:
            - {name: runs, mountPath: /data}
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeps-runs}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: aeps-sweep-shards
  labels: {app: aeps-sweep, aeps-step: shards}
spec:
  completionMode: Indexed      # each pod gets JOB_COMPLETION_INDEX = 0..completions-1
  completions: 8               # variants x shards: must match the prepared sweep
  parallelism: 8               # pods at once
  backoffLimit: 16             # retries over all indexes; a retried index reruns its shard (--force)
  template:
    metadata:
      labels: {app: aeps-sweep}
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.invalid/aeps:latest
          workingDir: /opt/aeps
          # The task script maps JOB_COMPLETION_INDEX to (variant, shard) and runs
          # aeps-cli run DIR/variants/<variant>/scenario.toml --shard <k>/<SHARDS> ...
          # --out DIR/shards/<variant>/<k>.
          command: [bash, /data/sweep/slurm/aeps-sweep.sbatch, task]
          env:
            - {name: AEPS_CLI, value: /usr/local/bin/aeps-cli}
          resources:
            requests: {cpu: "1", memory: 1Gi}
          volumeMounts:
            - {name: runs, mountPath: /data}
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeps-runs}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: aeps-sweep-merge
  labels: {app: aeps-sweep, aeps-step: merge}
spec:
  backoffLimit: 1
  template:
    metadata:
      labels: {app: aeps-sweep}
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.invalid/aeps:latest
          workingDir: /opt/aeps
          # aeps-cli merge per variant into /data/sweep/<variant>/, then
          # aeps-cli sweep --collect /data/sweep (writes sweep.csv, prints the table).
          command: [bash, /data/sweep/slurm/aeps-sweep.sbatch, merge]
          env:
            - {name: AEPS_CLI, value: /usr/local/bin/aeps-cli}
          volumeMounts:
            - {name: runs, mountPath: /data}
      volumes:
        - name: runs
          persistentVolumeClaim: {claimName: aeps-runs}
