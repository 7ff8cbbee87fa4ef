use trajbench_solvers::Nlp;
fn main() {
    for e in std::fs::read_dir("problems").unwrap() {
        let p = trajbench::problem::load(&e.unwrap().path()).unwrap();
        let nlp = trajbench::transcription::SingleShooting::new(&p).unwrap();
        let r = trajbench_solvers::derivative_check::check_first_derivatives(&nlp, &nlp.initial_point(), 1e-6).unwrap();
        let d = nlp.dims();
        let s = nlp.jacobian_structure();
        println!("{:24} nv={} eq={} ineq={} nnz={} err g={:.1e} jc={:.1e} jg={:.1e} lg={:.1e}", p.name, d.n_vars, d.n_eq, d.n_ineq, s.eq.nnz()+s.ineq.nnz(), r.gradient.0, r.jacobian_eq.0, r.jacobian_ineq.0, r.lagrangian_gradient.0);
    }
}
