fn main() {
    for e in std::fs::read_dir("problems").unwrap() {
        let p = e.unwrap().path();
        match trajbench::problem::load(&p) {
            Ok(pr) => println!("{}: ok n={} goal={:?} T={:.4}", pr.name, pr.robot.dof(), pr.guess.goal.iter().map(|x| x.to_degrees()).collect::<Vec<_>>(), pr.guess.duration),
            Err(e) => println!("{e}"),
        }
    }
    let bad = r#"
name = "x"
[robot]
kind = "serial"
lengths = [1, 0.8]
masses = [1.0, -2.0]
inertias = [0.1, 0.1]
[task]
start = [0.0, 0.1]
target_position = [5.0, 0.0]
"#;
    println!("{}", trajbench::problem::parse(bad, "bad.toml", "bad").unwrap_err());
    let bad2 = bad.replace("inertias", "inertia");
    println!("{}", trajbench::problem::parse(&bad2, "bad2.toml", "bad").unwrap_err());
    let bad3 = bad.replace("[1.0, -2.0]", "\"heavy\"");
    println!("{}", trajbench::problem::parse(&bad3, "bad3.toml", "bad").unwrap_err());
    let bad4 = bad.replace("[task]", "[task\n");
    println!("{}", trajbench::problem::parse(&bad4, "bad4.toml", "bad").unwrap_err());
    let bad5 = bad.replace("[1.0, -2.0]", "[1.0, 2.0]");
    println!("{}", trajbench::problem::parse(&bad5, "bad5.toml", "bad").unwrap_err());
    let bad6 = bad.replace("kind = \"serial\"", "kind = \"delta\"");
    println!("{}", trajbench::problem::parse(&bad6, "bad6.toml", "bad").unwrap_err());
}
