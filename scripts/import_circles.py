#!/usr/bin/env python3
# Import circles between the modules of each crate given (crates/*/src, src): builds the graph of
# crate::/super::/self:: paths in non-test code and prints its strongly connected components.
# For the binary's src/ it also checks its layers (docs/architecture.md section 1): cli imports
# nothing of app or commands; app imports cli and app only; a command imports cli, app and its own
# modules, never another command.
# Usage: scripts/import_circles.py src crates/*/src   (exit status 1 on a circle or a layer break)
import os,re,sys
def modname(root,path):
    rel=os.path.relpath(path,root)[:-3].split(os.sep)
    if rel[-1] in ('mod','lib','main'): rel=rel[:-1]
    return '::'.join(rel)
TESTS=re.compile(r'#\[cfg\([^\n]*\btest\b[^\n]*\)\]\n(?:pub(?:\(crate\))? )?mod [a-z_]*tests?\b|#\[cfg\(test\)\]\n(?:pub(?:\(crate\))? )?mod ')
def strip_tests(s):
    m=TESTS.search(s)
    return s if m is None else s[:m.start()]
def layer_break(m,t):
    """Why module m may not import t in the binary's layers, or None."""
    lm=m.split('::')[0] if m else ''
    lt=t.split('::')
    if lm=='cli' and lt[0] in ('app','commands'):
        return 'cli imports '+lt[0]
    if lm=='app' and lt[0]=='commands':
        return 'app imports a command'
    if lm=='commands' and lt[0]=='commands' and len(lt)>1 and m.split('::')[1:2]!=lt[1:2]:
        return 'a command imports another command'
    return None
found=False
for root in sys.argv[1:]:
    binary=os.path.exists(os.path.join(root,'main.rs'))
    mods={}
    for d,_,fs in os.walk(root):
        for f in fs:
            if f.endswith('.rs') and 'bin' not in d.split(os.sep):
                p=os.path.join(d,f); mods[modname(root,p)]=re.sub(r'//[^\n]*','',strip_tests(open(p).read()))
    names=set(mods)
    def resolve(m,path,is_dir_mod):
        parts=path.split('::')
        here=m.split('::') if m else []
        if parts[0]=='crate': base=[]; parts=parts[1:]
        elif parts[0]=='super':
            base=here if is_dir_mod else here[:-1]
            base=base[:-1]; parts=parts[1:]
        elif parts[0]=='self': base=here if is_dir_mod else here; parts=parts[1:]
        else: return None
        best=None
        for k in range(len(parts),0,-1):
            cand='::'.join(base+parts[:k])
            if cand in names: best=cand; break
        return best
    g={m:set() for m in mods}
    breaks=[]
    for m,s in mods.items():
        for path in re.findall(r'\b((?:crate|super|self)(?:::[A-Za-z_][A-Za-z0-9_]*)+)',s):
            t=resolve(m,path,True)
            if t is not None and t!=m and not m.startswith(t+'::') and t!='':
                g[m].add(t)
    if binary:
        for m in sorted(g):
            for t in sorted(g[m]):
                why=layer_break(m,t)
                if why: breaks.append(f'{m} -> {t} ({why})')
    # cycles via Tarjan SCC
    idx={};low={};st=[];on=set();sccs=[];c=[0]
    sys.setrecursionlimit(10000)
    def sc(v):
        idx[v]=low[v]=c[0];c[0]+=1;st.append(v);on.add(v)
        for w in g[v]:
            if w not in idx: sc(w);low[v]=min(low[v],low[w])
            elif w in on: low[v]=min(low[v],idx[w])
        if low[v]==idx[v]:
            comp=[]
            while True:
                w=st.pop();on.discard(w);comp.append(w)
                if w==v:break
            if len(comp)>1: sccs.append(comp)
    for v in g:
        if v not in idx: sc(v)
    found = found or bool(sccs) or bool(breaks)
    line=f'{root} {len(mods)} modules; circles: {sccs if sccs else "none"}'
    if binary: line+=f'; layer breaks: {breaks if breaks else "none"}'
    print(line)
sys.exit(1 if found else 0)
