//! Run the service without the CLI: `cargo run --release -p muplace-service --example serve -- 127.0.0.1:8080`.
//! (`muplace serve --addr ADDR` is the same thing.)

fn main() -> std::process::ExitCode {
    let addr = std::env::args().nth(1).unwrap_or_else(|| "127.0.0.1:8080".to_owned());
    let addr: std::net::SocketAddr = match addr.parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("serve: `{addr}` is not an address like 127.0.0.1:8080: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    match muplace_service::run(addr, muplace_service::ServiceConfig::default()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("serve: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
