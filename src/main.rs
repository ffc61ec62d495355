use clap::Parser;

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = dirocc::commands::Cli::parse();
    if let Err(e) = dirocc::commands::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
