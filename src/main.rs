use clap::Parser;

fn main() {
    let cli = septet::cli::Cli::parse();
    if let Err(e) = septet::cli::run(cli) {
        eprintln!("septet: {e}");
        std::process::exit(e.exit_code());
    }
}
