#!/usr/bin/env python3
# Import circles between the modules of each crate given (crates/*/src): builds the graph of
# crate::/super::/self:: paths in non-test code and prints its strongly connected components.
# Usage: scripts/import_circles.py crates/*/src   (exit status 1 when a circle exists)
import os,re,sys
def modname(root,path):
    rel=os.path.relpath(path,root)[:-3].split(os.sep)
    if rel[-1] in ('mod','lib'): rel=rel[:-1]
    return '::'.join(rel)
def strip_tests(s):
    i=s.find('#[cfg(test)]\nmod tests')
    if i<0: i=s.find('#[cfg(test)]\npub(crate) mod tests')
    return s if i<0 else s[:i]
found=False
for root in sys.argv[1:]:
    mods={}
    for d,_,fs in os.walk(root):
        for f in fs:
            if f.endswith('.rs') and 'bin' not in d.split(os.sep):
                p=os.path.join(d,f); mods[modname(root,p)]=strip_tests(open(p).read())
    names=set(mods)
    def resolve(m,path):
        parts=path.split('::')
        if parts[0]=='crate': base=[]; parts=parts[1:]
        elif parts[0]=='super': base=m.split('::')[:-1] if m else []; parts=parts[1:]
        elif parts[0]=='self': base=m.split('::') if m else []; parts=parts[1:]
        else: return None
        best=None
        for k in range(len(parts),0,-1):
            cand='::'.join(base+parts[:k])
            if cand in names: best=cand; break
        return best
    g={m:set() for m in mods}
    for m,s in mods.items():
        for path in re.findall(r'\b((?:crate|super|self)(?:::[A-Za-z_][A-Za-z0-9_]*)+)',s):
            t=resolve(m,path)
            if t is not None and t!=m and not m.startswith(t+'::') and t!='':
                g[m].add(t)
    # cycles via Tarjan SCC
    idx={};low={};st=[];on=set();sccs=[];c=[0]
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
    found = found or bool(sccs)
    print(root, len(mods), 'modules; circles:', sccs if sccs else 'none')
sys.exit(1 if found else 0)
