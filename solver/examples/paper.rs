fn main() {
    print!(
        "{}",
        feedtrack_solver::paper::report(&feedtrack_solver::paper::reproduce().unwrap())
    );
}
