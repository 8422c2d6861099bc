# A planned shoal sweep as a Kubernetes Indexed Job (documented, not tested in CI).
#
#   shoal sweep scenarios/paper-5-2.toml --param law.w-p=0.4,0.8,1.2 --seeds 100 \
#       --slurm /mnt/sweeps/wp --tasks 30 --cpus-per-task 2 --no-submit
#   kubectl apply -f sweep-job.yaml          # completions = the plan's `tasks` (plan.toml)
#   kubectl wait --for=condition=complete job/shoal-sweep-wp --timeout=24h
#   shoal sweep-collect /mnt/sweeps/wp       # on any machine that mounts the volume
#
# Each pod runs `shoal sweep-task DIR`, which reads its index from JOB_COMPLETION_INDEX (set by
# Kubernetes for Indexed Jobs). The plan directory must be on a volume every pod mounts
# read-write at the same path as where it was planned (plan.toml and sweep.sbatch name it), and
# the image must hold the same shoal version that planned it. A pod stopped by Kubernetes gets
# SIGTERM first: the task marks its chunk incomplete and the Job's retry (backoffLimitPerIndex)
# runs it again; a finished index run again does nothing.
apiVersion: batch/v1
kind: Job
metadata:
  name: shoal-sweep-wp
spec:
  completionMode: Indexed
  completions: 30            # the plan's tasks
  parallelism: 10            # as sbatch --array=…%10
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      terminationGracePeriodSeconds: 60
      containers:
        - name: task
          image: registry.example.invalid/shoal:0.1.0   # an image with the planning shoal on PATH
          # --jobs: runs at once, the pod's cores (the plan's --cpus-per-task)
          command: ["shoal", "sweep-task", "/mnt/sweeps/wp", "--jobs", "2"]
          resources:
            requests: { cpu: "2", memory: 1Gi }
            limits: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - name: sweeps
              mountPath: /mnt/sweeps
      volumes:
        - name: sweeps
          persistentVolumeClaim:
            claimName: shoal-sweeps      # ReadWriteMany
