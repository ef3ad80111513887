# Kinescope on Kubernetes: an Indexed Job of 4 pods, one per shard of the frame list,
# all writing into one shared ReadWriteMany volume.
#
#   kubectl apply -f deploy/kubernetes/render-job.yaml
#   kubectl wait --for=condition=complete job/kinescope-render --timeout=2h
#
# How the shards work: with completionMode Indexed, Kubernetes gives each pod a
# completion index 0..completions-1 in JOB_COMPLETION_INDEX (set automatically, nothing
# to configure). kinescope reads it as the shard index and takes the shard count from
# --shards (or KINESCOPE_SHARDS), so `completions`, `parallelism` and --shards below
# must be the same number: change all three together. Pod i renders frames i, i+4,
# i+8, ... of the list.
#
# Every pod mounts the same PersistentVolumeClaim at /frames and writes its frames
# (frame_NNNN.png, atomically) and its own manifest (manifest.shard-I-of-4.json) into
# /frames/motion_blur. --resume makes a retried pod (a crash, an eviction, a lost node)
# skip the frames already done, and makes rerunning the whole Job after a failure
# render only what is missing: a Job is immutable, so rerun with
#   kubectl delete job kinescope-render && kubectl apply -f deploy/kubernetes/render-job.yaml
# (the PVC is kept: `kubectl apply` leaves the existing claim alone).
#
# The image is deploy/Dockerfile's (scenes are in it at /scenes):
#   docker build -f deploy/Dockerfile -t registry.example.com/kinescope:0.1.0 .
#   docker push registry.example.com/kinescope:0.1.0
# and replace the image name below with yours.
---
# The shared output volume. ReadWriteMany needs a storage class that provides it (NFS,
# CephFS, Amazon EFS, Azure Files, Google Filestore, Longhorn RWX, ...); the default
# class of most clusters is ReadWriteOnce only, and then the pods on other nodes could
# not mount the claim. Set storageClassName to such a class.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: kinescope-frames
  labels:
    app.kubernetes.io/name: kinescope
spec:
  accessModes:
    - ReadWriteMany
  # storageClassName: nfs-client
  resources:
    requests:
      storage: 10Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: kinescope-render
  labels:
    app.kubernetes.io/name: kinescope
spec:
  completionMode: Indexed   # pod i gets JOB_COMPLETION_INDEX=i: the shard index
  completions: 4            # the number of shards (= --shards below)
  parallelism: 4            # all shards at once (lower it to use fewer nodes at a time)
  # Retries of failed pods, over all indexes; a retried pod resumes (--resume). On
  # Kubernetes 1.33+ (1.29+ with the feature gate) backoffLimitPerIndex: 2 instead
  # retries each shard on its own.
  backoffLimit: 8
  # activeDeadlineSeconds: 86400   # give up after a day
  ttlSecondsAfterFinished: 604800  # delete the finished Job (not the frames) after a week
  template:
    metadata:
      labels:
        app.kubernetes.io/name: kinescope
    spec:
      restartPolicy: Never        # a failed pod is replaced by a new one for its index
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001          # the image's kinescope user
        runAsGroup: 10001
        fsGroup: 10001            # makes the volume writable by it (where the driver honours fsGroup; NFS may need the export's owner set instead)
      containers:
        - name: render
          image: registry.example.com/kinescope:0.1.0
          imagePullPolicy: IfNotPresent
          # ENTRYPOINT is kinescope; $(THREADS) is expanded by Kubernetes from env below.
          args:
            - render
            - /scenes/motion_blur.ron
            - --out
            - /frames/motion_blur
            - --frames
            - 0-11
            - --shards
            - "4"                 # = completions
            - --threads
            - $(THREADS)
            - --resume
          env:
            # The CPUs requested, rounded up to a whole number: one render thread each.
            - name: THREADS
              valueFrom:
                resourceFieldRef:
                  containerName: render
                  resource: requests.cpu
                  divisor: "1"
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
            limits:
              cpu: "4"
              memory: 4Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: frames
              mountPath: /frames    # the same path in every pod; --out is under it
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: frames
          persistentVolumeClaim:
            claimName: kinescope-frames
        - name: tmp
          emptyDir: {}
