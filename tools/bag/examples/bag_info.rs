//! Prints `ros2 bag info`-style output: `bag_info <bag_dir_or_mcap>`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = std::env::args().nth(1).ok_or("usage: bag_info <bag>")?;
    let bag = tendon_bag::Bag::open(std::path::Path::new(&p))?;
    print!("{}", bag.info());
    Ok(())
}
