# The paper's study as a Kubernetes Indexed Job: one pod per shard. Kubernetes sets
# JOB_COMPLETION_INDEX; JOB_COMPLETIONS must equal spec.completions (rivernav reads both
# with `--shard auto`). Each pod writes /runs/shard-<index> on the shared volume; when the
# Job completes, merge them:
#
#   kubectl apply -f deploy/k8s-paper-job.yaml
#   kubectl wait --for=condition=complete job/rivernav-paper --timeout=4h
#   rivernav experiment merge /runs/shard-* --out /runs/paper   # e.g. in a one-off pod
#
# The image is deploy/Containerfile's (the headless binary, which carries its weights, and
# Mesa's Vulkan driver); `rivernav:latest` is the tag that file's build command gives it.
apiVersion: batch/v1
kind: Job
metadata:
  name: rivernav-paper
spec:
  completionMode: Indexed
  completions: 17
  parallelism: 17
  backoffLimit: 34
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: study
          image: rivernav:latest
          command: ["sh", "-c"]
          args:
            - exec rivernav experiment paper --scale paper --shard auto --out /runs/shard-$JOB_COMPLETION_INDEX
          env:
            - name: JOB_COMPLETIONS
              value: "17"
            - name: XDG_RUNTIME_DIR
              value: /tmp
          resources:
            requests: { cpu: "2", memory: 8Gi }
          volumeMounts:
            - { name: runs, mountPath: /runs }
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: rivernav-runs
