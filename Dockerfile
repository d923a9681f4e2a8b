# The uwbsim image of the README's Kubernetes Indexed Job: the binary and the shipped worlds and
# studies, run from /uwbsim so `worlds/studies/…` resolves. Build: docker build -t uwbsim:latest .
# (tools/check_container.sh checks this file and runs its build step where no Docker engine is.)
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked -p uwb-sim --bin uwbsim

FROM debian:bookworm-slim
COPY --from=build /src/target/release/uwbsim /usr/local/bin/uwbsim
COPY --from=build /src/worlds /uwbsim/worlds
WORKDIR /uwbsim
CMD ["uwbsim", "--help"]
