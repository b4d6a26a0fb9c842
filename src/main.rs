fn main() {
    println!("vplanet: under construction");
}
