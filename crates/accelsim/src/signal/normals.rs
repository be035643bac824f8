//! The white noise's standard normals: four Xoshiro256++ lanes per stream and a 256-layer
//! ziggurat, four draws at a time.
//!
//! # The stream format (value-stability contract)
//!
//! A simulation's white noise takes a [`NormalStream`] per axis and segment of 4096 samples,
//! keyed by [`crate::stream::segment_key`] from the axis's key (`signal::draws`).
//!
//! A [`NormalStream`] for the stream key k ([`crate::stream::key`]) holds four Xoshiro256++
//! generators (Blackman & Vigna, ACM TOMS 47(4), 2021), the *lanes*. Lane l (0 … 3) starts
//! from the words 4l … 4l + 3 of the SplitMix64 sequence seeded with k (Steele, Lea &
//! Flood, OOPSLA 2014). Draw n of the stream is lane n mod 4's draw ⌊n/4⌋, so the lanes
//! are drawn side by side, four normals in one step of vector code, and a stream's values
//! do not depend on how many are asked for at a time.
//!
//! Each lane's draw is Marsaglia and Tsang's ziggurat (J. Stat. Softw. 5(8), 2000) with
//! 256 layers of area v = 0.00492867323399 under f(x) = e^{−x²/2} and base r =
//! 3.6541528853610088 (tables `X`, `F` printed by `scripts/ziggurat_tables.py`;
//! the test checks them against the recurrence). From one 64-bit output w:
//!
//! ```text
//! i = w mod 256,   u = 2·(1 + (w ≫ 12)·2⁻⁵²) − 3 ∈ [−1, 1),   x = u·X[i]
//! |x| < X[i+1]  →  x                                                   (98.8 % of draws)
//! i = 0         →  ±(r + a), a = −ln(U₁)/r, b = −ln(U₂), repeated until 2b ≥ a²  (the tail)
//! otherwise     →  x if F[i+1] + (F[i] − F[i+1])·U < e^{−x²/2}, else a new draw     (a wedge)
//! ```
//!
//! with U, U₁, U₂ uniform from further outputs of the same lane (53 bits; U₁, U₂ ∈ (0, 1]).
//! The wedge's comparison is settled, where it can be, by the chord and tangents of f
//! between the wedge's corners (with a margin far above their rounding errors), and by
//! `exp` only in the thin band between them: the same decisions, hence the same draws, at
//! a fraction of the cost (`below_curve`).
//! The AVX2 path (chosen at run time, as by `signal::wide`) takes the first line four lanes
//! at a time and hands a lane that fails it to the same scalar code as the baseline path,
//! so the two paths give the same bits. Where the CPU has AVX-512F, VL and DQ, the same code is
//! compiled for them too (integer operations only change form there), and taken instead.
//!
//! This replaced one Xoshiro256++ per stream through `rand_distr::StandardNormal` (the
//! same method, one draw at a time) as the white noise's generator: a value-breaking
//! change, made for speed (docs/BENCHMARKS.md).

use crate::stream::{key, splitmix64, Process};

/// Largest x of the layers (the start of the tail).
const R: f64 = 3.654152885361009;

/// Relative margin of [`below_curve`]'s bounds: far above their rounding errors (a few
/// units in the last place, ≈ 1e-15 relative) and those of `exp`, so that a bound decides
/// only where `exp` would decide the same.
const WEDGE_MARGIN: f64 = 1e-12;

/// The wedge test of layer `i` ≥ 1: whether `y < f(t) = e^{−t²/2}` for `t = |x|` in
/// `[X[i+1], X[i])`, as computed by `exp`. f is concave for t < 1 and convex beyond (f'' =
/// (t² − 1)·f), so between the wedge's corners its chord lies below f on the concave side
/// and above it on the convex side, and its tangents (f(a)·(1 − a·(t − a)) at a corner a)
/// the other way round. Where y clears these bounds by [`WEDGE_MARGIN`] they decide; in the
/// thin band left, and in the one layer that holds t = 1, `exp` does. The same decisions as
/// `y < exp(−t²/2)` always, without `exp` for most wedge draws.
#[inline]
fn below_curve(i: usize, t: f64, y: f64) -> bool {
    wedge_bounds(i, t, y).unwrap_or_else(|| y < (-0.5 * t * t).exp())
}

/// [`below_curve`]'s bounds: `Some(decision)` where they settle it, `None` where `exp`
/// must.
#[inline]
fn wedge_bounds(i: usize, t: f64, y: f64) -> Option<bool> {
    let (t0, t1, f0, f1) = (X[i + 1], X[i], F[i + 1], F[i]);
    let margin = WEDGE_MARGIN * f0;
    let chord = f0 + (f1 - f0) * ((t - t0) / (t1 - t0));
    let (tan0, tan1) = (f0 * (1.0 - t0 * (t - t0)), f1 * (1.0 - t1 * (t - t1)));
    if t1 <= 1.0 {
        // Concave: chord ≤ f ≤ either tangent.
        if y < chord - margin {
            return Some(true);
        }
        if y > tan0.min(tan1) + margin {
            return Some(false);
        }
    } else if t0 >= 1.0 {
        // Convex: either tangent ≤ f ≤ chord.
        if y > chord + margin {
            return Some(false);
        }
        if y < tan0.max(tan1) - margin {
            return Some(true);
        }
    }
    None
}

/// Lanes per stream.
pub const LANES: usize = 4;

/// Layer edges: `x[0] = v/f(r)`, `x[1] = r`, …, `x[256] = 0` (decreasing), as
/// `scripts/ziggurat_tables.py` prints them.
#[rustfmt::skip]
const X: [f64; 257] = [
    3.91075795953709, 3.654152885361009, 3.4492782985609645, 3.320244733839166,
    3.224575052047029, 3.14788928951715, 3.083526132001233, 3.0278377917686354,
    2.978603279880845, 2.9343668672078542, 2.894121053612348, 2.8571387308721325,
    2.822877396825325, 2.7909211740007858, 2.7609440052788226, 2.732685359042827,
    2.705933656121858, 2.680514643284522, 2.6562830375755024, 2.6331163936303246,
    2.6109105184875485, 2.589575986706995, 2.5690354526805366, 2.5492215503234608,
    2.530075232158517, 2.5115444416253423, 2.4935830412696807, 2.4761499396691433,
    2.4592083743333113, 2.4427253181989568, 2.426670984935726, 2.4110184138996855,
    2.3957431197804806, 2.380822795170626, 2.3662370567158186, 2.35196722737766,
    2.3379961487950314, 2.324308018869623, 2.31088825059985, 2.2977233489013296,
    2.284800802722946, 2.272108990226824, 2.259637095172218, 2.2473750329458078,
    2.235313384928328, 2.2234433400909057, 2.2117566428825444, 2.200245546609648,
    2.1889027716247207, 2.1777214677386416, 2.166695180352646, 2.1558178198750633,
    2.1450836340462036, 2.13448718284432, 2.1240233156878157, 2.113687150684934,
    2.103474055713147, 2.0933796311370503, 2.083399693996552, 2.0735302635169788,
    2.0637675478099564, 2.054107931648865, 2.044547965215733, 2.0350843537278087,
    2.025713947862033, 2.0164337349043717, 2.007240830558685, 1.9981324713565642,
    1.9891060076155713, 1.9801588968985984, 1.9712886979317696, 1.962493064942462,
    1.953769742382734, 1.945116560006754, 1.936531428273759, 1.9280123340507183,
    1.9195573365912288, 1.9111645637692822, 1.9028322085484464, 1.89455852566871,
    1.8863418285347764, 1.8781804862909777, 1.8700729210692368, 1.8620176053976323,
    1.8540130597581481, 1.8460578502831198, 1.8381505865807286, 1.8302899196806666,
    1.8224745400917832, 1.8147031759641676, 1.8069745913486934, 1.7992875845475802,
    1.79164098655001, 1.7840336595472763, 1.776464495522345, 1.768932414909078,
    1.7614363653167067, 1.753975320315455, 1.746548278279493, 1.739154261283669,
    1.7317923140507072, 1.7244615029457757, 1.7171609150155407, 1.709889657069006,
    1.702646854797614, 1.6954316519322385, 1.6882432094348587, 1.6810807047228233,
    1.6739433309237604, 1.6668302961592867, 1.6597408228557895, 1.6526741470806485,
    1.6456295179023603, 1.6386061967731111, 1.631603456932422, 1.6246205828305684,
    1.6176568695705342, 1.6107116223673337, 1.603784156023583, 1.5968737944202613,
    1.5899798700216485, 1.5831017233934714, 1.5762387027333329, 1.5693901634125345,
    1.5625554675284397, 1.555733983466555, 1.5489250854715355, 1.5421281532263476,
    1.5353425714388431, 1.5285677294350246, 1.521803020758293, 1.5150478427739924,
    1.508301596278572, 1.5015636851127065, 1.4948335157777184, 1.4881104970546544,
    1.4813940396253757, 1.4746835556950255, 1.467978458615231, 1.4612781625074078,
    1.4545820818855233, 1.4478896312776697, 1.441200224845798, 1.4345132760029464,
    1.4278281970272904, 1.4211443986723231, 1.4144612897724647, 1.4077782768433715,
    1.4010947636762026, 1.3944101509250713, 1.3877238356868846, 1.381035211072742,
    1.3743436657700305, 1.367648583594318, 1.3609493430301018, 1.3542453167594306,
    1.3475358711773593, 1.3408203658931521, 1.3340981532160836, 1.3273685776246247,
    1.32063097521773, 1.313884673146869, 1.3071289890273539, 1.3003632303274337,
    1.2935866937335176, 1.2867986644897864, 1.2799984157103332, 1.2731852076618437,
    1.2663582870146883, 1.2595168860601442, 1.2526602218912979, 1.245787495544998,
    1.2388978911020274, 1.231990574742445, 1.225064693752808, 1.2181193754817266,
    1.2111537262399112, 1.2041668301405601, 1.197157747875586, 1.1901255154228016,
    1.1830691426787607, 1.1759876120114898, 1.1688798767268338, 1.1617448594415742,
    1.1545814503558518, 1.1473885054167339, 1.1401648443639958, 1.132909248648337,
    1.1256204592112944, 1.118297174115063, 1.1109380460092495, 1.1035416794202682,
    1.0961066278476035, 1.0886313906495142, 1.0811144096988894, 1.0735540657878717,
    1.0659486747575067, 1.0582964833260065, 1.0505956645862071, 1.0428443131393705,
    1.0350404398286053, 1.0271819660307513, 1.0192667174605292, 1.0112924174349784,
    1.0032566795395914, 0.9951569996299431, 0.9869907470938463, 0.9787551552889378,
    0.9704473110588646, 0.9620641432176052, 0.9536024098755727, 0.9450586844625711,
    0.9364293402808969, 0.9277105333962348, 0.918898183643735, 0.909987953490769,
    0.9009752244551745, 0.8918550707267924, 0.8826222295789101, 0.8732710680824946,
    0.8637955455468269, 0.8541891710015606, 0.8444449549024237, 0.8345553540795188,
    0.8245122087452886, 0.8143066701280643, 0.8039291169826649, 0.7933690588331528,
    0.7826150232995888, 0.7716544242167394, 0.7604734064220832, 0.7490566620095817,
    0.7373872114258386, 0.7254461409013035, 0.7132122851820227, 0.7006618410975844,
    0.6877678927862577, 0.6744998228274365, 0.660822574234206, 0.6466957148843889,
    0.6320722363750246, 0.6168969899962355, 0.6011046177439404, 0.5846167660937223,
    0.567338257040473, 0.5491517023130268, 0.5299097206464951, 0.5094233295859334,
    0.48744396612175434, 0.46363433677176324, 0.43751840218666266, 0.40838913458800075,
    0.3751213328504657, 0.33573751918045946, 0.2861745917472605, 0.2152418959132738,
    0.0,
];
/// f(x) = e^{−x²/2} at the layer edges.
#[rustfmt::skip]
const F: [f64; 257] = [
    0.0004774677645866553, 0.001260285930498598, 0.002609072746106363, 0.0040379725933718715,
    0.005522403299264754, 0.00705087547139211, 0.008616582769422917, 0.0102149714397311,
    0.011842757857943104, 0.013497450601780807, 0.015177088307982072, 0.01688008315259584,
    0.01860512127578335, 0.020351096230109354, 0.022117062707379922, 0.023902203305873237,
    0.025705804008632656, 0.027527235669693315, 0.02936593975823011, 0.03122141719202369,
    0.0330932194586887, 0.03498094146183307, 0.03688421568869115, 0.03880270740465692,
    0.04073611065607875, 0.04268414491661938, 0.044646552251446536, 0.046623094902089664,
    0.048613553216035145, 0.05061772386112179, 0.05263541827697365, 0.054666461325077916,
    0.05671069010639947, 0.058767952921137984, 0.060838108349751806, 0.06292102443797785,
    0.06501657797147044, 0.06712465382802399, 0.06924514439725027, 0.07137794905914197,
    0.07352297371424099, 0.07568013035919496, 0.07784933670237221, 0.08003051581494751,
    0.08222359581349568, 0.08442850957065466, 0.08664519445086778, 0.08887359206859423,
    0.09111364806670073, 0.09336531191302662, 0.09562853671335333, 0.09790327903921563,
    0.10018949876917202, 0.10248715894230627, 0.10479622562286706, 0.10711666777507288,
    0.10944845714721002, 0.11179156816424558, 0.11414597782825521, 0.11651166562603701,
    0.1188886134433457, 0.12127680548523544, 0.1236762282020514, 0.12608687022065035,
    0.12850872228047364, 0.13094177717412817, 0.13338602969216284, 0.13584147657175735,
    0.13830811644906432, 0.1407859498149683, 0.14327497897404712, 0.14577520800653793,
    0.14828664273312872, 0.15080929068241017, 0.15334316106083767, 0.15588826472506456,
    0.15844461415652022, 0.16101222343811766, 0.16359110823298295, 0.16618128576511007,
    0.16878277480185033, 0.17139559563815562, 0.17401977008249936, 0.17665532144440665,
    0.1793022745235304, 0.1819606556002165, 0.18463049242750454, 0.18731181422451693,
    0.19000465167119307, 0.1927090369043288, 0.1954250035148856, 0.1981525865465381,
    0.20089182249543133, 0.2036427493111215, 0.20640540639867933, 0.20917983462193565,
    0.21196607630785294, 0.2147641752520085, 0.21757417672517837, 0.2203961274810116,
    0.2232300757647896, 0.22607607132326488, 0.22893416541557748, 0.23180441082524852,
    0.2346868618732527, 0.23758157443217368, 0.2404886059414491, 0.243408015423712,
    0.24633986350223877, 0.2492842124195167, 0.25224112605694377, 0.25521066995567715,
    0.258192911338648, 0.2611879191337637, 0.26419576399831757, 0.26721651834463184,
    0.27025025636696, 0.2732970540696758, 0.27635698929678126, 0.2794301417627653,
    0.2825165930848494, 0.2856164268166581, 0.28872972848335393, 0.291856585618281,
    0.29499708780116257, 0.29815132669790134, 0.3013193961020341, 0.3045013919778963,
    0.30769741250555377, 0.3109075581275637, 0.31413193159763014, 0.3173706380312224,
    0.32062378495823013, 0.323891482377732, 0.3271738428149586, 0.3304709813805371,
    0.3337830158321085, 0.3371100666384128, 0.34045225704594545, 0.34380971314829134,
    0.3471825639582515, 0.3505709414828812, 0.35397498080156925, 0.3573948201472905,
    0.36083060099117575, 0.3642824681305496, 0.3677505697805962, 0.37123505766982134,
    0.3747360871394914, 0.3782538172472381, 0.38178841087503135, 0.38534003484173396,
    0.3889088600204646, 0.39249506146101076, 0.3960988185175471, 0.39972031498193167,
    0.4033597392228689, 0.40701728433124795, 0.4106931482719832, 0.4143875340427068,
    0.4181006498396846, 0.4218327092313533, 0.4255839313399006, 0.4293545410313415,
    0.43314476911457406, 0.4369548525499293, 0.4407850346677699, 0.44463556539772775,
    0.44850670150921407, 0.4523987068638825, 0.45631185268077357, 0.4602464178149235,
    0.46420268905027884, 0.46818096140782217, 0.47218153846988326, 0.4762047327216838,
    0.4802508659112497, 0.4843202694289116, 0.48841328470771206, 0.49253026364614866,
    0.4966715690547963, 0.5008375751284821, 0.5050286679458288, 0.5092452459981361,
    0.513487720749743, 0.5177565172322006, 0.5220520746747949, 0.5263748471741867,
    0.5307253044061939, 0.5351039323830196, 0.5395112342595446, 0.5439477311926499,
    0.5484139632579211, 0.5529104904285199, 0.5574378936214863, 0.5619967758172779,
    0.5665877632589518, 0.571211506738075, 0.5758686829752105, 0.5805599961036835,
    0.5852861792663003, 0.590047996335792, 0.5948462437709913, 0.5996817526221677,
    0.6045553907005495, 0.6094680649288954, 0.6144207238920768, 0.6194143606090392,
    0.6244500155502742, 0.6295287799281283, 0.63465179929096, 0.639820277456439,
    0.6450354808242519, 0.6502987431142946, 0.6556114705832247, 0.6609751477802414,
    0.6663913439123806, 0.6718617199007664, 0.6773880362225131, 0.6829721616487914,
    0.6886160830085271, 0.6943219161300326, 0.7000919181404901, 0.7059285013367974,
    0.7118342488823585, 0.7178119326349014, 0.7238645334728816, 0.7299952645658024,
    0.7362075981312667, 0.7425052963446362, 0.7488924472237267, 0.7553735065117545,
    0.7619533468415465, 0.7686373158033348, 0.7754313049861383, 0.7823418326598619,
    0.7893761435711986, 0.7965423304282546, 0.8038494831763895, 0.8113078743182199,
    0.8189291916094148, 0.8267268339520942, 0.8347162929929304, 0.8429156531184411,
    0.8513462584651237, 0.8600336212030086, 0.8690086880437932, 0.8783096558161468,
    0.8879846607633999, 0.898095921906304, 0.9087264400605629, 0.9199915050483602,
    0.9320600759689902, 0.945198953453078, 0.9598790918124159, 0.9771017012827313,
    1.0,
];

/// A stream of standard normal draws N(0, 1) in the format described in the module's
/// documentation.
#[derive(Debug, Clone)]
pub struct NormalStream {
    /// The lanes' Xoshiro256++ states: `s[word][lane]`.
    s: [[u64; LANES]; 4],
    /// The last step's four draws, of which the first `used` have been handed out.
    pending: [f64; LANES],
    used: usize,
}

impl NormalStream {
    /// The normals of `process` on `axis` of part number `part` under `seed` (the key of
    /// [`crate::stream::stream`]).
    pub fn new(seed: u64, part: u64, axis: usize, process: Process) -> NormalStream {
        NormalStream::from_key(key(seed, part, axis, process))
    }

    /// The stream whose lanes are seeded from `key` ([`crate::stream::key`]).
    pub fn from_key(key: u64) -> NormalStream {
        let mut z = key;
        let mut s = [[0u64; LANES]; 4];
        for l in 0..LANES {
            let lane = xoshiro_seed(&mut z);
            for (word, w) in s.iter_mut().zip(lane) {
                word[l] = w;
            }
        }
        NormalStream {
            s,
            pending: [0.0; LANES],
            used: LANES,
        }
    }

    /// The next draw.
    pub fn next_normal(&mut self) -> f64 {
        let mut one = [0.0];
        self.fill(&mut one);
        one[0]
    }

    /// Fills `out` with the next `out.len()` draws, in order.
    pub fn fill(&mut self, out: &mut [f64]) {
        let take = (LANES - self.used).min(out.len());
        out[..take].copy_from_slice(&self.pending[self.used..self.used + take]);
        self.used += take;
        let out = &mut out[take..];
        let whole = out.len() / LANES * LANES;
        let (steps, rest) = out.split_at_mut(whole);
        self.steps(steps);
        if !rest.is_empty() {
            let mut group = [0.0; LANES];
            self.steps(&mut group);
            rest.copy_from_slice(&group[..rest.len()]);
            self.pending = group;
            self.used = rest.len();
        }
    }

    /// `out.len() / 4` steps of the four lanes (`out.len()` a multiple of 4).
    fn steps(&mut self, out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if crate::signal::wide::avx512() {
            // SAFETY: the CPU has AVX-512F and VL (`wide::avx512`), and so AVX2.
            return unsafe { self.steps_avx512(out) };
        }
        #[cfg(target_arch = "x86_64")]
        if crate::signal::wide::avx2() {
            // SAFETY: the CPU has AVX2 (`wide::avx2`).
            return unsafe { self.steps_avx2(out) };
        }
        self.steps_scalar(out);
    }

    /// [`NormalStream::steps_lanes`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn steps_avx2(&mut self, out: &mut [f64]) {
        // SAFETY: this function's features are the body's.
        unsafe { self.steps_lanes(out) }
    }

    /// [`NormalStream::steps_lanes`] compiled where the CPU has AVX-512F, VL and DQ as well:
    /// the same AVX2 operations, on the same operands, which the compiler may lower to
    /// AVX-512's forms (a 64-bit rotation is one instruction there, three in AVX2). The
    /// integer results and so the bits are the same.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,avx512f,avx512vl")]
    unsafe fn steps_avx512(&mut self, out: &mut [f64]) {
        // SAFETY: this function's features include the body's.
        unsafe { self.steps_lanes(out) }
    }

    /// Lane `l`'s next Xoshiro256++ output.
    #[inline(always)]
    fn next_u64(&mut self, l: usize) -> u64 {
        let s = &mut self.s;
        let mut lane = [s[0][l], s[1][l], s[2][l], s[3][l]];
        let out = xoshiro_step(&mut lane);
        [s[0][l], s[1][l], s[2][l], s[3][l]] = lane;
        out
    }

    /// Lane `l`'s next uniform in (0, 1], 53 bits.
    fn uniform(&mut self, l: usize) -> f64 {
        ((self.next_u64(l) >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// The ziggurat's layer i, u and `x = u·X[i]` of the output `w`.
    #[inline(always)]
    fn layer(w: u64) -> (usize, f64, f64) {
        let i = (w & 0xff) as usize;
        let f = f64::from_bits((w >> 12) | 0x3FF0_0000_0000_0000);
        let u = (f + f) - 3.0;
        (i, u, u * X[i])
    }

    /// Lane `l`'s draw whose output `w` failed the first test: the tail, a wedge, or draws
    /// again (the rarely taken rest of the ziggurat).
    #[cold]
    #[inline(never)]
    fn rest(&mut self, l: usize, w: u64) -> f64 {
        let (mut i, mut u, mut x) = Self::layer(w);
        loop {
            if i == 0 {
                loop {
                    let a = -self.uniform(l).ln() / R;
                    let b = -self.uniform(l).ln();
                    if b + b >= a * a {
                        return if u < 0.0 { -(R + a) } else { R + a };
                    }
                }
            }
            if below_curve(i, x.abs(), F[i + 1] + (F[i] - F[i + 1]) * self.uniform(l)) {
                return x;
            }
            (i, u, x) = Self::layer(self.next_u64(l));
            if x.abs() < X[i + 1] {
                return x;
            }
        }
    }

    /// [`NormalStream::steps`], one lane at a time.
    fn steps_scalar(&mut self, out: &mut [f64]) {
        for group in out.chunks_exact_mut(LANES) {
            for (l, v) in group.iter_mut().enumerate() {
                let w = self.next_u64(l);
                let (i, _, x) = Self::layer(w);
                *v = if x.abs() < X[i + 1] {
                    x
                } else {
                    self.rest(l, w)
                };
            }
        }
    }

    /// [`NormalStream::steps`], the four lanes side by side in AVX2 registers: the same
    /// integer and IEEE 754 operations on the same operands as [`NormalStream::steps_scalar`]
    /// (no FMA), a lane that fails the first test finished by [`NormalStream::rest`].
    ///
    /// # Safety
    /// The CPU must have AVX2; the body is inlined into [`NormalStream::steps_avx2`] and
    /// [`NormalStream::steps_avx512`], which enable it.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn steps_lanes(&mut self, out: &mut [f64]) {
        use std::arch::x86_64::*;
        // SAFETY (every load and store below): `[u64; 4]` and each group of `out` are 32
        // bytes, read and written unaligned; the table indices are ≤ 255 + 1 < 257.
        let load = |w: &[u64; LANES]| unsafe { _mm256_loadu_si256(w.as_ptr().cast()) };
        let store = |v: __m256i, w: &mut [u64; LANES]| unsafe {
            _mm256_storeu_si256(w.as_mut_ptr().cast(), v)
        };
        // The lanes' states between memory (`self.s`) and four registers.
        let restore = |s: &[[u64; LANES]; 4]| [load(&s[0]), load(&s[1]), load(&s[2]), load(&s[3])];
        let save = |regs: [__m256i; 4], s: &mut [[u64; LANES]; 4]| {
            for (v, w) in regs.into_iter().zip(s.iter_mut()) {
                store(v, w);
            }
        };
        let [mut s0, mut s1, mut s2, mut s3] = restore(&self.s);
        let byte = _mm256_set1_epi64x(0xff);
        let one = _mm256_set1_epi64x(0x3FF0_0000_0000_0000);
        let three = _mm256_set1_pd(3.0);
        let sign = _mm256_set1_pd(-0.0);
        for group in out.chunks_exact_mut(LANES) {
            let sum = _mm256_add_epi64(s0, s3);
            let rot = _mm256_or_si256(_mm256_slli_epi64::<23>(sum), _mm256_srli_epi64::<41>(sum));
            let w = _mm256_add_epi64(rot, s0);
            let t = _mm256_slli_epi64::<17>(s1);
            s2 = _mm256_xor_si256(s2, s0);
            s3 = _mm256_xor_si256(s3, s1);
            s1 = _mm256_xor_si256(s1, s2);
            s0 = _mm256_xor_si256(s0, s3);
            s2 = _mm256_xor_si256(s2, t);
            s3 = _mm256_or_si256(_mm256_slli_epi64::<45>(s3), _mm256_srli_epi64::<19>(s3));
            // The tables read lane by lane (faster here than AVX2's gathers): each lane's
            // X[i] and X[i + 1] in one 16-byte load, the four pairs then sorted into the
            // vector of X[i] and that of X[i + 1] by two shuffles.
            let mut i = [0u64; LANES];
            unsafe { _mm256_storeu_si256(i.as_mut_ptr().cast(), _mm256_and_si256(w, byte)) };
            // SAFETY: i[k] ≤ 255, so X[i[k]] and X[i[k] + 1] are within the 257 entries.
            let pair = |k: usize| unsafe { _mm_loadu_pd(X.as_ptr().add(i[k] as usize)) };
            let lo = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(0)), pair(2));
            let hi = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(pair(1)), pair(3));
            let xi = _mm256_unpacklo_pd(lo, hi);
            let xi1 = _mm256_unpackhi_pd(lo, hi);
            let f = _mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64::<12>(w), one));
            let u = _mm256_sub_pd(_mm256_add_pd(f, f), three);
            let x = _mm256_mul_pd(u, xi);
            let inside = _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(sign, x), xi1);
            unsafe { _mm256_storeu_pd(group.as_mut_ptr(), x) };
            let ok = _mm256_movemask_pd(inside);
            if ok != 0b1111 {
                save([s0, s1, s2, s3], &mut self.s);
                let mut words = [0u64; LANES];
                store(w, &mut words);
                for (l, v) in group.iter_mut().enumerate() {
                    if ok & (1 << l) == 0 {
                        *v = self.rest(l, words[l]);
                    }
                }
                [s0, s1, s2, s3] = restore(&self.s);
            }
        }
        save([s0, s1, s2, s3], &mut self.s);
    }
}

/// `F` as rand_distr 0.6 rounds it: the same but for entries 0, 3 and 94, one unit in the
/// last place apart (its table was printed from another computation). [`ClassicNormals`]
/// must reproduce that crate's draws bit for bit, so it takes the crate's values.
const F_CLASSIC: [f64; 257] = {
    let mut f = F;
    f[0] = 0.000477467764586655;
    f[3] = 0.004037972593371872;
    f[94] = 0.2064054063986793;
    f
};

/// One Xoshiro256++ generator and, drawn from it, the standard normals of
/// `rand_distr::StandardNormal` (version 0.6) bit for bit: the generator seeded as
/// `rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(key)` (the four state words are the
/// first four outputs of SplitMix64 from `key`), the same 256-layer ziggurat as
/// [`NormalStream`]'s lanes (`X` and `F_CLASSIC`), and that crate's rarely taken steps: the
/// tail from two `Open01` uniforms, the wedge against `exp` with a `[0, 1)` uniform of 53
/// bits (decided as `exp` decides, mostly without it: `below_curve`). The slow noise's
/// terms draw from these, one stream per term: the format their seeded values have always
/// had (its tests compare with `rand_distr` itself).
#[derive(Debug, Clone)]
pub struct ClassicNormals {
    s: [u64; 4],
}

impl ClassicNormals {
    /// The stream of `key` ([`crate::stream::stream`]'s generator).
    pub fn from_key(key: u64) -> ClassicNormals {
        let mut z = key;
        ClassicNormals {
            s: xoshiro_seed(&mut z),
        }
    }

    /// The generator's next output.
    #[inline(always)]
    fn next_u64(&mut self) -> u64 {
        xoshiro_step(&mut self.s)
    }

    /// The next standard normal.
    #[inline]
    pub fn next_normal(&mut self) -> f64 {
        let w = self.next_u64();
        let (i, _, x) = NormalStream::layer(w);
        if x.abs() < X[i + 1] {
            x
        } else {
            self.rest(w)
        }
    }

    /// rand_distr's `StandardUniform` f64: the top 53 bits, times 2⁻⁵³, in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// rand_distr's `Open01` f64: the top 52 bits as the fraction of a number in [1, 2),
    /// less 1 − 2⁻⁵³, in (0, 1).
    fn open01(&mut self) -> f64 {
        f64::from_bits((self.next_u64() >> 12) | 0x3FF0_0000_0000_0000) - (1.0 - f64::EPSILON / 2.0)
    }

    /// The draw whose output `w` failed the first test, as rand_distr finishes it.
    #[cold]
    #[inline(never)]
    fn rest(&mut self, w: u64) -> f64 {
        let (mut i, mut u, mut x) = NormalStream::layer(w);
        loop {
            if i == 0 {
                // The tail, with rand_distr's loop and signs.
                let (mut a, mut b) = (1.0f64, 0.0f64);
                while -2.0 * b < a * a {
                    let (a1, b1) = (self.open01(), self.open01());
                    a = a1.ln() / R;
                    b = b1.ln();
                }
                return if u < 0.0 { a - R } else { R - a };
            }
            // rand_distr compares with (−x·x/2).exp(); (−0.5·|x|)·|x| is the same number
            // (a factor of 2 moves no rounding), which `below_curve` decides as exp does.
            let y = F_CLASSIC[i + 1] + (F_CLASSIC[i] - F_CLASSIC[i + 1]) * self.uniform();
            if below_curve(i, x.abs(), y) {
                return x;
            }
            (i, u, x) = NormalStream::layer(self.next_u64());
            if x.abs() < X[i + 1] {
                return x;
            }
        }
    }
}

/// A Xoshiro256++ state seeded from SplitMix64 at `z`: its next four outputs, as
/// `rand_xoshiro`'s `seed_from_u64` seeds it (and each lane of a [`NormalStream`]).
fn xoshiro_seed(z: &mut u64) -> [u64; 4] {
    let mut s = [0u64; 4];
    for w in s.iter_mut() {
        *w = splitmix64(z);
    }
    if s == [0; 4] {
        // Xoshiro's one forbidden state, never met: SplitMix64 would have to give four
        // zeros in a row. Any fixed non-zero word keeps the rule total.
        s[0] = 1;
    }
    s
}

/// One step of Xoshiro256++ (Blackman & Vigna) on the state `s`: its output.
#[inline(always)]
fn xoshiro_step(s: &mut [u64; 4]) -> u64 {
    let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
    let t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = s[3].rotate_left(45);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::wide;
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_wedge_bounds_decide_as_exp_does() {
        // In every layer's wedge: t spread over [X[i+1], X[i]), y over the wedge's height
        // (as the generator draws it) and y within a few units in the last place of
        // exp(−t²/2), where a bound would first go wrong. Each decision must be exp's.
        let mut rng = crate::stream::stream(11, 0, 0, Process::WhiteNoise);
        let mut unit = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        let (mut decided, mut drawn) = (0u64, 0u64);
        for i in 1..256 {
            for _ in 0..2000 {
                let t = X[i + 1] + (X[i] - X[i + 1]) * unit();
                let e = (-0.5 * t * t).exp();
                let y = F[i + 1] + (F[i] - F[i + 1]) * unit();
                let k = (unit() * 17.0) as i64 - 8;
                let near = f64::from_bits((e.to_bits() as i64 + k) as u64);
                for (y, counted) in [(y, true), (near, false)] {
                    let b = wedge_bounds(i, t, y);
                    if let Some(d) = b {
                        assert_eq!(d, y < e, "layer {i}, t {t}, y {y}");
                    }
                    assert_eq!(below_curve(i, t, y), y < e);
                    if counted {
                        drawn += 1;
                        decided += b.is_some() as u64;
                    }
                }
            }
        }
        // Most wedge draws need no exp (the band between chord and tangent is thin).
        let share = decided as f64 / drawn as f64;
        eprintln!("wedge draws settled by the bounds: {:.1} %", 100.0 * share);
        assert!(share > 0.9, "bounds decided {share:.3} of the wedge draws");
    }

    #[test]
    fn classic_normals_are_rand_distr_standard_normal_bit_for_bit() {
        use rand_distr::{Distribution, StandardNormal};
        // 2²⁰ draws per key: about 12 600 through the wedges and 270 through the tail.
        for key in [0u64, 1, 99, 2026, 0xdead_beef] {
            let mut ours = ClassicNormals::from_key(key);
            let mut theirs = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(key);
            for k in 0..1 << 20 {
                let (a, b): (f64, f64) = (ours.next_normal(), StandardNormal.sample(&mut theirs));
                assert_eq!(a.to_bits(), b.to_bits(), "key {key}, draw {k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn tables_follow_the_recurrence() {
        let f = |x: f64| (-0.5 * x * x).exp();
        let v = 0.00492867323399;
        assert_eq!(X[1], R);
        assert!((X[0] - v / f(R)).abs() <= 1e-14 * X[0]);
        for i in 1..255 {
            let next = (-2.0 * (f(X[i]) + v / X[i]).ln()).sqrt();
            assert!((X[i + 1] - next).abs() <= 1e-12 * next, "layer {i}");
            // Each rectangle's area is v.
            assert!(
                (X[i] * (F[i + 1] - F[i]) - v).abs() < 1e-9 * v,
                "area of layer {i}"
            );
        }
        assert_eq!(X[256], 0.0);
        for i in 0..257 {
            assert!((F[i] - f(X[i])).abs() <= 1e-15, "F[{i}]");
        }
    }

    #[test]
    fn lanes_are_xoshiro256plusplus_seeded_by_splitmix64() {
        let mut s = NormalStream::from_key(99);
        let mut z = 99u64;
        for l in 0..LANES {
            let mut seed = [0u8; 32];
            for w in 0..4 {
                seed[8 * w..8 * w + 8].copy_from_slice(&splitmix64(&mut z).to_le_bytes());
            }
            let mut reference = rand_xoshiro::Xoshiro256PlusPlus::from_seed(seed);
            for _ in 0..10 {
                assert_eq!(s.next_u64(l), reference.next_u64());
            }
        }
    }

    /// Two ways of drawing 2¹⁸ normals from the same streams give the same bits and leave
    /// the lanes in the same state.
    fn same_draws(
        one: impl Fn(&mut NormalStream, &mut [f64]),
        other: impl Fn(&mut NormalStream, &mut [f64]),
    ) {
        for key in [0, 7, 2026] {
            let mut a = NormalStream::from_key(key);
            let mut b = a.clone();
            let mut va = vec![0.0; 1 << 18];
            let mut vb = vec![0.0; 1 << 18];
            one(&mut a, &mut va);
            other(&mut b, &mut vb);
            assert!(va.iter().zip(&vb).all(|(x, y)| x.to_bits() == y.to_bits()));
            assert_eq!(a.s, b.s, "key {key}");
        }
    }

    #[test]
    fn the_avx2_path_gives_the_baseline_bits() {
        if !wide::has_avx2() {
            return;
        }
        same_draws(|s, v| s.fill(v), |s, v| wide::baseline(|| s.fill(v)));
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx512_path_gives_the_avx2_bits() {
        if !wide::has_avx512() {
            return;
        }
        // SAFETY (both): the CPU has AVX-512F and VL, checked above (and so AVX2).
        same_draws(
            |s, v| unsafe { s.steps_avx512(v) },
            |s, v| unsafe { s.steps_avx2(v) },
        );
    }

    #[test]
    fn pieces_of_any_size_give_the_same_draws() {
        let mut whole = vec![0.0; 5000];
        NormalStream::from_key(3).fill(&mut whole);
        for piece in [1, 2, 3, 5, 7, 256, 4093] {
            let mut s = NormalStream::from_key(3);
            let mut got = Vec::new();
            while got.len() < whole.len() {
                let mut buf = vec![0.0; piece.min(whole.len() - got.len())];
                s.fill(&mut buf);
                got.extend_from_slice(&buf);
            }
            assert_eq!(got, whole, "pieces of {piece}");
        }
        let mut s = NormalStream::from_key(3);
        assert!((0..9).all(|n| s.next_normal().to_bits() == whole[n].to_bits()));
    }

    /// The fraction of draws below each of 12 points against Φ there: n = 2²⁴ draws, each
    /// count within 4 binomial standard deviations; and the mean and variance within 4
    /// standard errors. Two-sided, P(|z| > 4) = 6.3·10⁻⁵ per check, so the 14 checks fail
    /// by chance with probability ≤ 8.9·10⁻⁴ (family-wise ≥ 99.9 %).
    #[test]
    fn draws_follow_the_standard_normal_law() {
        let n = 1usize << 24;
        let mut v = vec![0.0; n];
        NormalStream::new(1, 0, 0, Process::WhiteNoise).fill(&mut v);
        // Φ(x) = 1 − erfc(x/√2)/2 at x = 0, 1, 2, 3, r and 4 (Abramowitz & Stegun, table
        // 26.1; Φ(r) and Φ(4.5) from erfc: 1 − Φ(r) = 1.2902e-4, the mass beyond the
        // ziggurat's base).
        let upper = [
            (0.0, 0.5),
            (1.0, 0.841_344_746_068_543),
            (2.0, 0.977_249_868_051_821),
            (3.0, 0.998_650_101_968_370),
            (R, 1.0 - 1.290_162_438_269_506_5e-4),
            (4.0, 0.999_968_328_758_166_9),
        ];
        let mut points: Vec<(f64, f64)> = upper.iter().map(|&(x, p)| (-x, 1.0 - p)).collect();
        points.extend(upper.iter().skip(1).copied());
        points.push((4.5, 0.999_996_602_326_875_3));
        for (x, p) in points {
            let below = v.iter().filter(|&&d| d < x).count() as f64;
            let sd = (n as f64 * p * (1.0 - p)).sqrt();
            assert!(
                (below - n as f64 * p).abs() < 4.0 * sd,
                "P(X < {x}): {} against {p} (±{})",
                below / n as f64,
                4.0 * sd / n as f64
            );
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 4.0 / (n as f64).sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 4.0 * (2.0 / n as f64).sqrt(),
            "variance {var}"
        );
    }

    #[test]
    fn streams_of_different_keys_differ() {
        let a = NormalStream::new(1, 0, 0, Process::WhiteNoise).next_normal();
        let b = NormalStream::new(1, 0, 1, Process::WhiteNoise).next_normal();
        let c = NormalStream::new(2, 0, 0, Process::WhiteNoise).next_normal();
        assert!(a != b && a != c && b != c);
    }
}
