# syntax=docker/dockerfile:1
# The Kinescope image: the release binary and the scenes/ folder, nothing else.
#
# Build from the repository root (the context must be the root: the build needs
# Cargo.toml, Cargo.lock, src/ and the files Cargo.toml names; .dockerignore keeps
# target/ and .git out of the context):
#
#   docker build -f deploy/Dockerfile -t kinescope:0.1.0 \
#       --build-arg KINESCOPE_COMMIT="$(git rev-parse HEAD)" .
#
# Run (frames land in the mounted folder; the scenes are in the image at /scenes):
#
#   docker run --rm -v "$PWD/frames:/frames" kinescope:0.1.0 \
#       render /scenes/minimal.ron --out /frames/minimal --frames 0-23
#
# (the container runs as uid 10001: the host folder must be writable by it, e.g.
# `mkdir -p frames && chmod 777 frames`, or add `--user "$(id -u):$(id -g)"`).

ARG RUST_VERSION=1.95

# ---------------------------------------------------------------- builder
FROM rust:${RUST_VERSION}-slim-bookworm AS builder
WORKDIR /src

# build.rs records the commit for `kinescope --version`; there is no .git in the
# context (and no git in this image), so pass it in.
ARG KINESCOPE_COMMIT=unknown
ENV KINESCOPE_COMMIT=${KINESCOPE_COMMIT}

# The whole (filtered) context: a manifest-only layer for the dependencies does not
# work here, as cargo refuses Cargo.toml without the files of the bench, test and
# default-run targets it names. BuildKit cache mounts keep the registry and target/
# between builds instead (never in the image), so a rebuild only compiles what changed.
COPY . .
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin kinescope \
    && install -D -m 0755 target/release/kinescope /out/kinescope

# ---------------------------------------------------------------- runtime
FROM debian:bookworm-slim AS runtime

# The binary needs only glibc, libm and libgcc_s, all in bookworm-slim (the builder is
# bookworm too, so the glibc versions match).
RUN groupadd --system --gid 10001 kinescope \
    && useradd --system --uid 10001 --gid kinescope --home-dir /frames --no-create-home \
        --shell /usr/sbin/nologin kinescope \
    && install -d -o kinescope -g kinescope -m 0755 /frames

COPY --from=builder /out/kinescope /usr/local/bin/kinescope
# Whole: scenes reference textures and meshes relative to themselves (assets/...).
COPY --chown=root:root scenes/ /scenes/

USER 10001:10001
# The default output folder (out/<scene>) is relative to here; mount a volume at /frames.
WORKDIR /frames
ENTRYPOINT ["kinescope"]
CMD ["--help"]
