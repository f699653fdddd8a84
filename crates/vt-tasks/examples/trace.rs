//! Prints a time trace of one scripted trial: object and palm heights, contacts, arm slide.
//! Rapier only: it prints the backend's contact pairs (`RapierSim::debug_pairs`).
//! `cargo run --release -p vt-tasks --example trace -- OBJECT [SEED]`
use vt_sim::{Body, ObjectId, Simulator};
use vt_tasks::eval::{GraspPolicy, Step};
use vt_tasks::grasp::scripted::{ScriptConfig, ScriptedGrasp};
use vt_tasks::grasp::ReferenceGrasp;
use vt_tasks::*;

fn main() -> anyhow::Result<()> {
    let obj = std::env::args().nth(1).unwrap_or("ball".into());
    let seed: u64 = std::env::args().nth(2).map_or(0, |s| s.parse().unwrap());
    let scene = GraspScene::new(&SceneConfig::default(), &obj, None)?;
    let grasp = ReferenceGrasp::load(grasp_path(&scene.object.name))?;
    let model = scene.spec.robot.clone();
    let mut policy = ScriptedGrasp::new(
        model.clone(),
        scene.hand.clone(),
        grasp,
        ScriptConfig::default(),
    )?;
    let mut sim = vt_sim::RapierSim::with_config(scene.spec.clone(), scene.config.rapier.clone())?;
    let mut ep = HandEpisode::new(&scene.hand, model.num_dofs(), 5, ObjectProbe::default());
    ep.reset(&mut sim, seed)?;
    policy.reset(&ep.obs, seed)?;
    let policy_start = ep.obs.q.clone();
    for k in 0..800 {
        let Step::Continue(mode) = policy.act(&ep.obs, &mut ep.commands)? else {
            break;
        };
        if std::env::var("NOMOVE").is_ok() {
            ep.commands.copy_from_slice(&policy_start);
        }
        ep.mode = mode;
        if let Err(f) = ep.advance(&mut sim) {
            println!("stopped: {}", f.name());
            break;
        }
        let (obs, cmd) = (&ep.obs, &ep.commands);
        if let Ok(pt) = std::env::var("PIC_T") {
            let pt: f64 = pt.parse().unwrap();
            if (obs.time - pt).abs() < 0.006 {
                let poses: Vec<_> = (0..model.links.len())
                    .map(|l| sim.link_pose(vt_sim::LinkId(l)))
                    .collect::<Result<_, _>>()?;
                let img = vt_tasks::results::picture::grasp_picture(
                    &model,
                    &scene.hand,
                    &poses,
                    &vt_tasks::results::picture::Surroundings {
                        object: (&scene.object, obs.object_pose),
                        table: scene.spec.table.as_ref(),
                        view_size: (640, 480),
                    },
                )?;
                img.write_png("/tmp/trace.png")?;
            }
        }
        if k % 10 == 0 {
            let o = obs.object_pose.translation.vector;
            let p = obs.palm_pose.translation.vector;
            let touching: Vec<String> = obs
                .contacts
                .iter()
                .filter(|c| c.other == Body::Object(ObjectId(0)))
                .map(|c| format!("{}:{:.1}", &model.links[c.link.0].name, c.normal_force))
                .collect();
            let table: Vec<String> = obs
                .contacts
                .iter()
                .filter(|c| c.other == Body::Table)
                .map(|c| format!("{}:{:.1}", &model.links[c.link.0].name, c.normal_force))
                .collect();
            if std::env::var("PAIRS").is_ok() {
                println!(
                    "   pairs {:?}",
                    sim.debug_pairs()
                        .iter()
                        .map(|(a, b, i)| (a >> 64, a & 0xffff, b >> 64, b & 0xffff, *i))
                        .collect::<Vec<_>>()
                );
            }
            println!("t={:.2} obj=({:.3},{:.3},{:.3}) rise={:.3} palm=({:.3},{:.3},{:.3}) ARTy={:.3}/{:.3} obj:{:?} table:{:?}", obs.time, o.x, o.y, o.z, o.z - obs.object_rest_z, p.x, p.y, p.z, obs.q[1], cmd[1], touching, table);
        }
    }
    Ok(())
}
