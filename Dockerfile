# dolfinx_halo on Debian's FEniCSx. Debian 13 (dolfinx 0.9) by default;
# --build-arg DEBIAN_RELEASE=bookworm for Debian 12 (dolfinx 0.5).
#   podman build -t dolfinx_halo .                    # the application
#   podman build --target test -t dolfinx_halo:test . # also runs the test suite
#   podman build --target results --output type=local,dest=out .
#                       # runs the reproduction (every scene: demo_all) and copies
#                       # results/ and REPRODUCTION.md out of the build into ./out;
#                       # --build-arg SCENE=demo_halo --build-arg SCENE_ARGS=--quick for one
#                       # scene (docker: docker build --target results --output out .)
ARG DEBIAN_RELEASE=trixie
FROM docker.io/library/debian:${DEBIAN_RELEASE} AS app
ENV DEBIAN_FRONTEND=noninteractive \
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 \
    OMPI_MCA_rmaps_base_oversubscribe=1
WORKDIR /opt/dolfinx_halo
COPY setup.sh ./
RUN ./setup.sh deps && rm -rf /var/lib/apt/lists/*
COPY . .
RUN ./setup.sh
ENV PATH=/opt/dolfinx_halo/.venv/bin:$PATH
CMD ["mpirun", "-n", "2", "python", "-m", "dolfinx_halo", "demo_merge"]

FROM app AS test
RUN ./setup.sh test

# the reproduction, run in the build (a scene that reports an unresolved state exits 3: its
# figures and summary are still the results)
FROM app AS reproduce
ARG SCENE=demo_all
ARG SCENE_ARGS=
RUN mpirun -n 2 python -m dolfinx_halo "$SCENE" $SCENE_ARGS || [ $? -eq 3 ]

FROM scratch AS results
COPY --from=reproduce /opt/dolfinx_halo/results /
COPY --from=reproduce /opt/dolfinx_halo/REPRODUCTION.md /
