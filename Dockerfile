# The flexarm binary and the shipped scenes, for array jobs (docs/cluster.md).
# The build step is the README's (`cargo build --release -p flexarm`).
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release -p flexarm

FROM debian:bookworm-slim
COPY --from=build /src/target/release/flexarm /usr/local/bin/flexarm
COPY scenes /opt/flexarm/scenes
WORKDIR /opt/flexarm
ENTRYPOINT []
CMD ["flexarm", "--help"]
