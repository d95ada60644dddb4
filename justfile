# Convenience recipes; every one is a plain cargo command (just is never required).

default: test

# The README's test command.
test:
    cargo test --workspace

# Formatting and lints, as CI runs them.
lint:
    cargo fmt --all --check
    cargo clippy --workspace --all-targets -- -D warnings
    RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

# Everything CI runs.
ci:
    bash .ci/run

# Criterion benchmarks (results go in docs/BENCHMARKS.md).
bench:
    cargo bench -p pickup-benches

# Check that the leaf crates package on their own.
package:
    cargo package -p dh-kin --allow-dirty
    cargo package -p quintic --allow-dirty
    cargo package -p cosine-ga --allow-dirty
    cargo package -p apf-plan --allow-dirty

# The paper's experiments.
paper:
    cargo run --release -p pickup-pipeline -- plan scenarios/paper/general-obstacle.toml
    cargo run --release -p pickup-pipeline -- plan scenarios/paper/local-minimum.toml
    cargo run --release -p pickup-pipeline -- plan scenarios/paper/local-minimum-table9.toml
    cargo run --release -p pickup-pipeline -- compare scenarios/paper/apf-vs-rrt-2d.toml
